use pyo3::prelude::*;

#[pymodule]
fn _cram(_m: &Bound<'_, PyModule>) -> PyResult<()> {
    Ok(())
}
