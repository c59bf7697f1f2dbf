//! `Cram`: the CRAM network on its own, for function approximation and inspection.

use std::path::PathBuf;

use cram_core::network::{BasisKind, Cram, CramConfig, OffsetScheme, Site};
use numpy::PyArray1;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::convert::{array1, array2, rows, scalar, size, to_python, vector, ArrayPair};
use crate::errors::{IntoPyErr, OrPyErr};

/// A CMAC-RBF Associative Memory: a CMAC whose cells carry radial basis functions.
///
/// The index input selects one cell per layer (cells of `cell_sizes`, layers displaced by
/// `offsets`); within a cell an RBF over the state input weights it; the output is the
/// normalised weighted sum. `predict` and `basis` only read the memory; `learn` enters cells
/// (creating them, moving their RBF centres) and takes one LMS step. Cells live in a sparse
/// memory: only those visited are stored.
///
/// Args:
///     index_dim: Inputs that select the cells (the desired trajectory in the controllers).
///     state_dim: Inputs of the RBFs (0: a plain CMAC over the index input).
///     outputs: Outputs per evaluation.
///     cell_sizes: Cell size along each index input (`index_dim` numbers).
///     layers: Layers `L`: the cells active at each input.
///     offsets: `"uniform"` (Albus) or `"asymmetric"` displacement of the layers.
///     basis: `"cram"` (spline × RBF), `"cmac"` (spline alone) or `"binary"` (Albus's cells).
///     sigma: RBF width over the state input.
///     max_cells: The most cells the memory may store; an evaluation past it fails.
///     reserve_cells: Cells preallocated, so that learning allocates nothing until that many exist.
///
/// Raises:
///     ConfigError: A size, width or option out of range, naming it.
#[pyclass(name = "Cram", module = "cram._cram")]
pub struct PyCram {
    inner: Cram,
    site: Site,
}

fn parse_offsets(s: &str) -> PyResult<OffsetScheme> {
    match s {
        "uniform" => Ok(OffsetScheme::Uniform),
        "asymmetric" => Ok(OffsetScheme::Asymmetric),
        other => Err(PyValueError::new_err(format!("`offsets` must be 'uniform' or 'asymmetric', got {other:?}"))),
    }
}

fn parse_basis(s: &str) -> PyResult<BasisKind> {
    match s {
        "cram" => Ok(BasisKind::Cram),
        "cmac" => Ok(BasisKind::Cmac),
        "binary" => Ok(BasisKind::Binary),
        other => Err(PyValueError::new_err(format!("`basis` must be 'cram', 'cmac' or 'binary', got {other:?}"))),
    }
}

impl PyCram {
    /// Wrap a network (e.g. a copy of a controller's).
    pub fn from_network(inner: Cram) -> Self {
        let site = inner.new_site();
        Self { inner, site }
    }

    fn dims(&self) -> (usize, usize, usize) {
        let c = self.inner.config();
        (c.index_dim, c.state_dim, c.outputs)
    }
}

#[pymethods]
impl PyCram {
    #[new]
    #[pyo3(signature = (index_dim, state_dim, outputs, cell_sizes, layers=25, offsets="uniform", basis="cram", sigma=0.1, max_cells=1<<20, reserve_cells=4096))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        index_dim: i128,
        state_dim: i128,
        outputs: i128,
        cell_sizes: &Bound<'_, PyAny>,
        layers: i128,
        offsets: &str,
        basis: &str,
        sigma: f64,
        max_cells: i128,
        reserve_cells: i128,
    ) -> PyResult<Self> {
        let config = CramConfig {
            layers: size("layers", layers)?,
            offsets: parse_offsets(offsets)?,
            basis: parse_basis(basis)?,
            sigma,
            max_cells: size("max_cells", max_cells)?,
            reserve_cells: size("reserve_cells", reserve_cells)?,
            ..CramConfig::new(
                size("index_dim", index_dim)?,
                size("state_dim", state_dim)?,
                size("outputs", outputs)?,
                vector("cell_sizes", cell_sizes)?,
            )
        };
        let inner = Cram::new(config).or_py()?;
        let site = inner.new_site();
        Ok(Self { inner, site })
    }

    /// The network's configuration.
    ///
    /// Returns:
    ///     A dict of the constructor's arguments.
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, self.inner.config())
    }

    /// The output `Γŵ` at an input, changing nothing.
    ///
    /// Cells not stored yet count as fresh: zero weights, centre at the state input.
    ///
    /// Args:
    ///     index_input: Shape (index_dim,), or (N, index_dim) for N inputs.
    ///     state_input: Shape (state_dim,) or (N, state_dim); None when `state_dim` is 0.
    ///
    /// Returns:
    ///     Shape (outputs,), or (N, outputs) for N inputs.
    ///
    /// Raises:
    ///     ValueError: A wrong shape or a non-finite number, naming the argument.
    #[pyo3(signature = (index_input, state_input=None))]
    fn predict<'py>(
        &self,
        py: Python<'py>,
        index_input: &Bound<'py, PyAny>,
        state_input: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (di, ds, no) = self.dims();
        let (idx, n, batched) = rows("index_input", index_input, di)?;
        let st = match state_input {
            Some(s) => {
                let (st, m, _) = rows("state_input", s, ds)?;
                if m != n {
                    return Err(PyValueError::new_err(format!("`state_input` has {m} rows, `index_input` has {n}")));
                }
                st
            }
            None if ds == 0 => Vec::new(),
            None => return Err(PyValueError::new_err(format!("`state_input` with {ds} columns is required"))),
        };
        let net = &self.inner;
        let mut out = crate::convert::zeros("index_input", n, no)?;
        let out = py.detach(|| -> Result<Vec<f64>, cram_core::network::NetworkError> {
            for k in 0..n {
                net.predict(&idx[k * di..(k + 1) * di], &st[k * ds..(k + 1) * ds], &mut out[k * no..(k + 1) * no])?;
            }
            Ok(out)
        });
        let out = out.or_py()?;
        if batched {
            Ok(array2(py, out, no)?.into_any())
        } else {
            Ok(array1(py, &out).into_any())
        }
    }

    /// The active cells and the normalised basis at one input, changing nothing.
    ///
    /// Args:
    ///     index_input: Shape (index_dim,).
    ///     state_input: Shape (state_dim,); None when `state_dim` is 0.
    ///
    /// Returns:
    ///     `(cells, basis)`: the active cell of each layer (-1 where it is not stored yet) and its
    ///     basis value, each of shape (layers,).
    ///
    /// Raises:
    ///     ValueError: A wrong shape or a non-finite number, naming the argument.
    #[pyo3(signature = (index_input, state_input=None))]
    fn basis<'py>(
        &self,
        py: Python<'py>,
        index_input: &Bound<'py, PyAny>,
        state_input: Option<&Bound<'py, PyAny>>,
    ) -> ArrayPair<'py, i64, f64> {
        let (di, ds, no) = self.dims();
        let idx = crate::convert::vector_len("index_input", index_input, di)?;
        let st = match state_input {
            Some(s) => crate::convert::vector_len("state_input", s, ds)?,
            None => vec![0.0; ds],
        };
        let mut out = vec![0.0; no];
        let p = self.inner.predict(&idx, &st, &mut out).or_py()?;
        let cells: Vec<i64> =
            p.cells.iter().map(|&c| if c == cram_core::network::NO_CELL { -1 } else { c as i64 }).collect();
        Ok((PyArray1::from_vec(py, cells), array1(py, &p.basis)))
    }

    /// One LMS step toward `target` at an input: `w += rate · F̄ (target − Γŵ)`.
    ///
    /// Enters the active cells (creating them, moving their RBF centres). Batched inputs take one
    /// step per row, in order.
    ///
    /// Args:
    ///     index_input: Shape (index_dim,), or (N, index_dim).
    ///     state_input: Shape (state_dim,) or (N, state_dim); None when `state_dim` is 0.
    ///     target: Shape (outputs,), or (N, outputs).
    ///     rate: The learning rate, ≥ 0.
    ///
    /// Returns:
    ///     The output before the step, shaped as `target`.
    ///
    /// Raises:
    ///     ValueError: A wrong shape, a non-finite number or a negative `rate`, naming the argument.
    ///     ConfigError: An update that would overflow (refused).
    ///     CapacityError: The memory is full (`max_cells`).
    #[pyo3(signature = (index_input, state_input, target, rate))]
    fn learn<'py>(
        &mut self,
        py: Python<'py>,
        index_input: &Bound<'py, PyAny>,
        state_input: Option<&Bound<'py, PyAny>>,
        target: &Bound<'py, PyAny>,
        rate: f64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (di, ds, no) = self.dims();
        let rate = scalar("rate", rate)?;
        if rate < 0.0 {
            return Err(PyValueError::new_err(format!("`rate` must be >= 0, got {rate}")));
        }
        let (idx, n, batched) = rows("index_input", index_input, di)?;
        let st = match state_input {
            Some(s) => rows("state_input", s, ds)?.0,
            None if ds == 0 => Vec::new(),
            None => return Err(PyValueError::new_err(format!("`state_input` with {ds} columns is required"))),
        };
        let (tg, m, _) = rows("target", target, no)?;
        if st.len() != n * ds || m != n {
            return Err(PyValueError::new_err(format!("`index_input`, `state_input` and `target` must have {n} rows")));
        }
        let (net, site) = (&mut self.inner, &mut self.site);
        let mut out = crate::convert::zeros("index_input", n, no)?;
        // Err(Ok(network error)) or Err(Err(refused update)).
        let out = py.detach(|| -> Result<Vec<f64>, Result<cram_core::network::NetworkError, String>> {
            for k in 0..n {
                net.evaluate(site, &idx[k * di..(k + 1) * di], &st[k * ds..(k + 1) * ds]).map_err(Ok)?;
                let (y, target) = (&mut out[k * no..(k + 1) * no], &tg[k * no..(k + 1) * no]);
                net.output(site, y);
                // The core skips a non-finite update (the control loop must go on); here it is an error.
                if let Some(j) = y.iter().zip(target).position(|(y, t)| !(rate * (t - y)).is_finite()) {
                    return Err(Err(format!(
                        "`rate` = {rate:e} times the error of output {j} (row {k}) is not finite: \
                         the update would overflow and is refused; lower `rate` or `target`"
                    )));
                }
                net.learn(site, target, rate);
            }
            Ok(out)
        });
        let out = out.map_err(|e| e.map_or_else(crate::errors::ConfigError::new_err, IntoPyErr::into_py_err))?;
        if batched {
            Ok(array2(py, out, no)?.into_any())
        } else {
            Ok(array1(py, &out).into_any())
        }
    }

    /// Cells stored so far.
    #[getter]
    fn stored_cells(&self) -> usize {
        self.inner.stored_cells()
    }

    /// The Euclidean norm of all weights.
    #[getter]
    fn weight_norm(&self) -> f64 {
        self.inner.weight_norm()
    }

    /// Write the network to a versioned, checksummed file, atomically.
    ///
    /// Args:
    ///     path: The file to write.
    ///
    /// Raises:
    ///     OSError: The file cannot be written.
    fn save(&self, path: PathBuf) -> PyResult<()> {
        self.inner.save(&path).or_py()
    }

    /// A network saved with `save`, restored exactly.
    ///
    /// Args:
    ///     path: The file to read.
    ///
    /// Returns:
    ///     The network.
    ///
    /// Raises:
    ///     CheckpointError: A damaged, foreign or future-version file.
    ///     OSError: The file cannot be read.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        crate::convert::existing_file(&path)?;
        let inner = Cram::load(&path).or_py()?;
        let site = inner.new_site();
        Ok(Self { inner, site })
    }

    fn __repr__(&self) -> String {
        let c = self.inner.config();
        format!(
            "Cram(index_dim={}, state_dim={}, outputs={}, layers={}, stored_cells={})",
            c.index_dim,
            c.state_dim,
            c.outputs,
            c.layers,
            self.inner.stored_cells()
        )
    }
}
