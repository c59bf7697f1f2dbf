//! The trial log: every signal of a trial, preallocated for its whole length and written in
//! place, row-major `(steps, width)`, so it is handed to NumPy once without a copy per step.

use nalgebra::{SVector, Vector3};
use serde::{Deserialize, Serialize};

use crate::controller::Signals;

/// One trial's time series. Each field is a flat row-major array with `len` rows.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TrialLog {
    /// Number of joints (width of the per-joint arrays).
    pub joints: usize,
    /// Coordinates of the tip arrays: 2 for a planar arm, 3 for a spatial one.
    #[serde(default = "planar_tip")]
    pub tip_dims: usize,
    /// Rows recorded.
    pub len: usize,
    /// Time, s (len).
    pub t: Vec<f64>,
    /// Link angles θ (len × joints).
    pub theta: Vec<f64>,
    /// Link rates θ̇ (len × joints).
    pub theta_dot: Vec<f64>,
    /// Motor angles φ (len × joints); NaN-free zeros on a rigid arm.
    pub phi: Vec<f64>,
    /// Motor rates φ̇ (len × joints).
    pub phi_dot: Vec<f64>,
    /// Desired angles θ_d (len × joints).
    pub theta_d: Vec<f64>,
    /// Desired rates θ̇_d (len × joints).
    pub theta_dot_d: Vec<f64>,
    /// Desired accelerations θ̈_d (len × joints).
    pub theta_ddot_d: Vec<f64>,
    /// Tip position (len × tip_dims), m.
    pub tip: Vec<f64>,
    /// Desired tip position (len × tip_dims), m.
    pub tip_d: Vec<f64>,
    /// Tip velocity (len × tip_dims), m/s.
    pub tip_velocity: Vec<f64>,
    /// Desired tip velocity (len × tip_dims), m/s.
    pub tip_velocity_d: Vec<f64>,
    /// Torque u applied by the actuator (len × joints), N·m.
    pub torque: Vec<f64>,
    /// Torque the controller commanded (len × joints), N·m: `torque` unless a limit acted.
    #[serde(default)]
    pub torque_command: Vec<f64>,
    /// ‖z1‖, ‖z2‖, ‖z3‖ (len × 3).
    pub z_norm: Vec<f64>,
    /// ‖r1‖, ‖r2‖, ‖r3‖ (len × 3).
    pub r_norm: Vec<f64>,
}

/// One row of the log, as the loop produces it.
pub(crate) struct Row<'a, const N: usize> {
    pub t: f64,
    pub theta: &'a SVector<f64, N>,
    pub theta_dot: &'a SVector<f64, N>,
    pub motors: Option<(SVector<f64, N>, SVector<f64, N>)>,
    pub theta_d: &'a SVector<f64, N>,
    pub theta_dot_d: &'a SVector<f64, N>,
    pub theta_ddot_d: &'a SVector<f64, N>,
    pub tip: &'a Vector3<f64>,
    pub tip_d: &'a Vector3<f64>,
    pub tip_velocity: &'a Vector3<f64>,
    pub tip_velocity_d: &'a Vector3<f64>,
    pub torque: &'a SVector<f64, N>,
    pub torque_command: &'a SVector<f64, N>,
    pub signals: &'a Signals,
}

impl TrialLog {
    /// Bytes [`with_tip_dims`](Self::with_tip_dims) allocates for `rows` rows of `joints`
    /// joints with tip arrays of `tip_dims` coordinates (2 planar, 3 spatial; for the memory
    /// budget).
    pub fn bytes(joints: usize, tip_dims: usize, rows: usize) -> u128 {
        let tip_dims = tip_dims.clamp(2, 3);
        crate::budget::bytes(&[(rows, 8 * (1 + 9 * joints + 4 * tip_dims + 2 * 3))])
    }

    /// A log with room for `rows` rows of a `joints`-joint arm, all allocated now.
    pub fn with_capacity(joints: usize, rows: usize) -> Self {
        Self::with_tip_dims(joints, 2, rows)
    }

    /// [`with_capacity`](Self::with_capacity) with tip arrays of `tip_dims` (2 or 3) coordinates.
    pub fn with_tip_dims(joints: usize, tip_dims: usize, rows: usize) -> Self {
        let tip_dims = tip_dims.clamp(2, 3);
        let per_joint = || vec![0.0; rows * joints];
        let pair = || vec![0.0; rows * tip_dims];
        Self {
            joints,
            tip_dims,
            len: 0,
            t: vec![0.0; rows],
            theta: per_joint(),
            theta_dot: per_joint(),
            phi: per_joint(),
            phi_dot: per_joint(),
            theta_d: per_joint(),
            theta_dot_d: per_joint(),
            theta_ddot_d: per_joint(),
            tip: pair(),
            tip_d: pair(),
            tip_velocity: pair(),
            tip_velocity_d: pair(),
            torque: per_joint(),
            torque_command: per_joint(),
            z_norm: vec![0.0; rows * 3],
            r_norm: vec![0.0; rows * 3],
        }
    }

    /// Rows it can hold.
    pub fn capacity(&self) -> usize {
        self.t.len()
    }

    /// Write one row in place; rows beyond the capacity are dropped (never reallocates).
    pub(crate) fn record<const N: usize>(&mut self, row: &Row<'_, N>) {
        let k = self.len;
        if k >= self.capacity() || N != self.joints {
            return;
        }
        let put = |dst: &mut Vec<f64>, src: &[f64]| dst[k * src.len()..(k + 1) * src.len()].copy_from_slice(src);
        self.t[k] = row.t;
        put(&mut self.theta, row.theta.as_slice());
        put(&mut self.theta_dot, row.theta_dot.as_slice());
        if let Some((phi, phi_dot)) = &row.motors {
            put(&mut self.phi, phi.as_slice());
            put(&mut self.phi_dot, phi_dot.as_slice());
        }
        put(&mut self.theta_d, row.theta_d.as_slice());
        put(&mut self.theta_dot_d, row.theta_dot_d.as_slice());
        put(&mut self.theta_ddot_d, row.theta_ddot_d.as_slice());
        let d = self.tip_dims;
        put(&mut self.tip, &row.tip.as_slice()[..d]);
        put(&mut self.tip_d, &row.tip_d.as_slice()[..d]);
        put(&mut self.tip_velocity, &row.tip_velocity.as_slice()[..d]);
        put(&mut self.tip_velocity_d, &row.tip_velocity_d.as_slice()[..d]);
        put(&mut self.torque, row.torque.as_slice());
        put(&mut self.torque_command, row.torque_command.as_slice());
        put(&mut self.z_norm, &row.signals.z_norm);
        put(&mut self.r_norm, &row.signals.r_norm);
        self.len += 1;
    }

    /// The names of the time series, in the order [`into_columns`](Self::into_columns) gives
    /// them: the one list the binding and Python read.
    pub const COLUMNS: [&'static str; 16] = [
        "t",
        "theta",
        "theta_dot",
        "phi",
        "phi_dot",
        "theta_d",
        "theta_dot_d",
        "theta_ddot_d",
        "tip",
        "tip_d",
        "tip_velocity",
        "tip_velocity_d",
        "torque",
        "torque_command",
        "z_norm",
        "r_norm",
    ];

    /// Every time series with its name and width (values a row), in [`COLUMNS`](Self::COLUMNS)
    /// order; `t` has width 1.
    pub fn into_columns(self) -> [(&'static str, Vec<f64>, usize); 16] {
        let (n, d) = (self.joints, self.tip_dims);
        let c = Self::COLUMNS;
        [
            (c[0], self.t, 1),
            (c[1], self.theta, n),
            (c[2], self.theta_dot, n),
            (c[3], self.phi, n),
            (c[4], self.phi_dot, n),
            (c[5], self.theta_d, n),
            (c[6], self.theta_dot_d, n),
            (c[7], self.theta_ddot_d, n),
            (c[8], self.tip, d),
            (c[9], self.tip_d, d),
            (c[10], self.tip_velocity, d),
            (c[11], self.tip_velocity_d, d),
            (c[12], self.torque, n),
            (c[13], self.torque_command, n),
            (c[14], self.z_norm, 3),
            (c[15], self.r_norm, 3),
        ]
    }

    /// Drop the unused tail so every array has exactly `len` rows (no reallocation).
    pub fn truncate_to_len(&mut self) {
        let (k, n) = (self.len, self.joints);
        self.t.truncate(k);
        for v in [
            &mut self.theta,
            &mut self.theta_dot,
            &mut self.phi,
            &mut self.phi_dot,
            &mut self.theta_d,
            &mut self.theta_dot_d,
            &mut self.theta_ddot_d,
            &mut self.torque,
            &mut self.torque_command,
        ] {
            v.truncate(k * n);
        }
        for v in [&mut self.tip, &mut self.tip_d, &mut self.tip_velocity, &mut self.tip_velocity_d] {
            v.truncate(k * self.tip_dims);
        }
        self.z_norm.truncate(k * 3);
        self.r_norm.truncate(k * 3);
    }
}

fn planar_tip() -> usize {
    2
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The budget's count is what a log allocates, for planar (2) and spatial (3) tips: a
    /// count with a fixed two tip columns under-estimates the spatial log and fails here.
    #[test]
    fn bytes_count_every_column_a_log_allocates() {
        for (joints, tip_dims) in [(1, 2), (2, 2), (2, 3), (7, 3)] {
            let log = TrialLog::with_tip_dims(joints, tip_dims, 5);
            let floats: usize = log.into_columns().iter().map(|(_, values, _)| values.len()).sum();
            assert_eq!(TrialLog::bytes(joints, tip_dims, 5), 8 * floats as u128, "{joints} joints, {tip_dims}-D tip");
        }
    }

    #[test]
    fn columns_name_every_time_series_once_with_its_width() {
        let log = TrialLog::with_capacity(2, 3);
        let json = serde_json::to_value(&log).unwrap();
        let mut fields: Vec<&str> = json
            .as_object()
            .unwrap()
            .keys()
            .map(String::as_str)
            .filter(|k| !["joints", "tip_dims", "len"].contains(k))
            .collect();
        let mut columns = TrialLog::COLUMNS.to_vec();
        fields.sort_unstable();
        columns.sort_unstable();
        assert_eq!(fields, columns);
        for (name, values, width) in log.clone().into_columns() {
            assert_eq!(values.len(), 3 * width, "{name}");
            assert_eq!(json[name].as_array().unwrap().len(), values.len(), "{name}");
        }
        // A spatial arm's log has three tip coordinates.
        let spatial = TrialLog::with_tip_dims(7, 3, 4);
        for (name, values, width) in spatial.into_columns() {
            assert_eq!(values.len(), 4 * width, "{name}");
            if name.starts_with("tip") {
                assert_eq!(width, 3, "{name}");
            }
        }
    }
}
