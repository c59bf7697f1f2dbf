//! Read-only evaluation: the output and basis a query would see, without creating cells or
//! moving centres (for inspection and for predicting with a trained network).

use super::basis::{nearest, normalise_cram, normalise_spline, squared_distance};
use super::{BasisKind, Cram, NetworkError, INDEX_LIMIT, NO_CELL};

/// Active cells (`NO_CELL` where not stored yet) and normalised basis of a read-only query.
#[derive(Debug, Clone, PartialEq)]
pub struct Prediction {
    /// The active cell of each layer, or `NO_CELL` if it does not exist yet.
    pub cells: Vec<u32>,
    /// Normalised basis per layer.
    pub basis: Vec<f64>,
}

impl Cram {
    /// `Γŵ` at `(index, state)` written into `out`, reading the memory only: a cell that is not
    /// stored yet counts as fresh (zero weights, centre at `state`), stored centres stay where
    /// they are. Allocates its per-layer scratch; for the control loop use
    /// [`evaluate`](Cram::evaluate) and [`output`](Cram::output).
    pub fn predict(&self, index: &[f64], state: &[f64], out: &mut [f64]) -> Result<Prediction, NetworkError> {
        let c = self.config();
        let (l, d) = (c.layers, c.index_dim);
        if index.len() != d {
            return Err(NetworkError::Dimension { field: "index", expected: d, actual: index.len() });
        }
        if state.len() != c.state_dim {
            return Err(NetworkError::Dimension { field: "state", expected: c.state_dim, actual: state.len() });
        }
        if out.len() != c.outputs {
            return Err(NetworkError::Dimension { field: "out", expected: c.outputs, actual: out.len() });
        }
        if !index.iter().all(|x| x.is_finite()) {
            return Err(NetworkError::NonFinite { field: "index" });
        }
        if !state.iter().all(|x| x.is_finite()) {
            return Err(NetworkError::NonFinite { field: "state" });
        }
        let mut cells = vec![NO_CELL; l];
        let mut spline = vec![0.0; l];
        let mut d2 = vec![0.0; l];
        let mut coords = vec![0i64; d];
        for j in 0..l {
            let mut f = 1.0;
            for (i, k) in coords.iter_mut().enumerate() {
                let s = index[i] / c.cell_sizes[i];
                if s.is_nan() || s.abs() > INDEX_LIMIT {
                    return Err(NetworkError::OutOfRange {
                        field: "index",
                        component: i,
                        value: index[i],
                        limit: INDEX_LIMIT * c.cell_sizes[i],
                    });
                }
                let s = s + self.offset(j, i);
                let floor = s.floor();
                let h = s - floor;
                let g = h * (1.0 - h);
                f *= g * g;
                *k = floor as i64;
            }
            spline[j] = f;
            if let Some(id) = self.find_cell(j, &coords) {
                cells[j] = id;
                d2[j] = squared_distance(state, self.cell_centre(id));
            }
        }
        let mut basis = vec![0.0; l];
        match c.basis {
            BasisKind::Cram => {
                let d_min = nearest(&spline, &d2);
                normalise_cram(&spline, &mut d2, d_min, 1.0 / (2.0 * c.sigma * c.sigma), &mut vec![0.0; l], &mut basis)
            }
            BasisKind::Cmac => normalise_spline(&spline, &mut basis),
            BasisKind::Binary => basis.fill(1.0 / l as f64),
        }
        out.fill(0.0);
        for (&id, &b) in cells.iter().zip(&basis) {
            if id != NO_CELL {
                for (o, &w) in out.iter_mut().zip(self.cell_weights(id)) {
                    *o += b * w;
                }
            }
        }
        Ok(Prediction { cells, basis })
    }
}
