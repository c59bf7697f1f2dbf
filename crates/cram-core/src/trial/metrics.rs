//! Per-trial metrics, accumulated in the loop without storing the time series.

use nalgebra::{SVector, Vector3};
use serde::{Deserialize, Serialize};

/// How a trial ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum TrialStatus {
    /// Ran to the end of the trajectory.
    Completed,
    /// A signal left its bound (or turned non-finite); the data up to then is kept.
    Diverged {
        /// Time of the first violation, s.
        time: f64,
        /// Which signal, bound and value.
        message: String,
    },
    /// The controller failed (e.g. a network's memory is full).
    Failed {
        /// Time of the failure, s.
        time: f64,
        /// The controller's error.
        message: String,
    },
    /// Stopped on request (Ctrl-C, a stop event) before the end; the data up to then is kept.
    Interrupted {
        /// Time at which it stopped, s.
        time: f64,
    },
}

impl TrialStatus {
    /// "completed", "diverged", "failed" or "interrupted".
    pub fn label(&self) -> &'static str {
        match self {
            Self::Completed => "completed",
            Self::Diverged { .. } => "diverged",
            Self::Failed { .. } => "failed",
            Self::Interrupted { .. } => "interrupted",
        }
    }

    /// The message of a diverged, failed or interrupted trial.
    pub fn message(&self) -> Option<&str> {
        match self {
            Self::Completed => None,
            Self::Diverged { message, .. } | Self::Failed { message, .. } => Some(message),
            Self::Interrupted { .. } => Some("interrupted before the end of the trial"),
        }
    }

    /// When a trial that did not complete stopped, s.
    pub fn time(&self) -> Option<f64> {
        match *self {
            Self::Completed => None,
            Self::Diverged { time, .. } | Self::Failed { time, .. } | Self::Interrupted { time } => Some(time),
        }
    }
}

/// What one trial measured. Errors are Cartesian, at the tip. Two are equal when they hold
/// the same bits (`==` compares floats by their bits, so an undefined metric's NaN equals
/// itself: equality means "the same result", as determinism and checkpoint tests need).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TrialMetrics {
    /// How it ended.
    pub status: TrialStatus,
    /// Control periods run.
    pub steps: usize,
    /// RMS tip position error over the trial, m (the learning curve).
    pub rms_tip_error: f64,
    /// Largest tip position error, m.
    pub peak_tip_error: f64,
    /// RMS tip velocity error, m/s.
    pub rms_tip_velocity_error: f64,
    /// Residual vibration: RMS tip velocity error over the final hold phase, m/s.
    pub residual_vibration: f64,
    /// RMS tip position error over the final hold phase, m.
    pub hold_rms_tip_error: f64,
    /// RMS joint angle error `sqrt(mean ‖θ − θ_d‖²)` over the trial, rad: the learning curve
    /// of a joint-space task. Undefined (NaN) in the results of checkpoints written before it;
    /// an undefined value is left out of files (it reads back as undefined), so such a
    /// checkpoint saves to the same bytes.
    #[serde(default = "undefined", skip_serializing_if = "is_undefined")]
    pub rms_joint_error: f64,
    /// RMS torque `sqrt(mean ‖u‖²)`, N·m.
    pub rms_torque: f64,
    /// RMS torque increment between periods `sqrt(mean ‖u_k − u_{k−1}‖²)`, N·m: a chatter measure.
    pub rms_torque_increment: f64,
    /// Largest |u| of any joint, N·m.
    pub peak_torque: f64,
    /// Fraction of control periods in which the actuator's torque or rate limit changed the
    /// commanded torque (0 without limits).
    #[serde(default)]
    pub saturated_fraction: f64,
    /// Cells stored over all networks at the end of the trial.
    pub stored_cells: usize,
    /// Norm of all weights at the end of the trial.
    pub weight_norm: f64,
}

impl PartialEq for TrialMetrics {
    fn eq(&self, other: &Self) -> bool {
        let same = |a: &MetricValue, b: &MetricValue| match (a, b) {
            (MetricValue::Count(x), MetricValue::Count(y)) => x == y,
            (MetricValue::Real(x), MetricValue::Real(y)) => x.to_bits() == y.to_bits(),
            _ => false,
        };
        self.status == other.status && self.values().iter().zip(other.values().iter()).all(|(a, b)| same(a, b))
    }
}

/// The value of a metric an older file does not hold.
fn undefined() -> f64 {
    f64::NAN
}

/// Whether a metric is undefined (left out of files, read back as [`undefined`]).
fn is_undefined(x: &f64) -> bool {
    x.is_nan()
}

/// Running sums for [`TrialMetrics`].
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Accumulator {
    steps: usize,
    tip_error_sq: f64,
    peak_tip_error: f64,
    tip_velocity_error_sq: f64,
    hold_steps: usize,
    hold_velocity_error_sq: f64,
    hold_error_sq: f64,
    joint_error_sq: f64,
    torque_sq: f64,
    increment_sq: f64,
    peak_torque: f64,
    limited_steps: usize,
}

impl Accumulator {
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub fn add<const N: usize>(
        &mut self,
        in_hold: bool,
        tip: &Vector3<f64>,
        tip_d: &Vector3<f64>,
        velocity: &Vector3<f64>,
        velocity_d: &Vector3<f64>,
        joint_error: &SVector<f64, N>,
        u: &SVector<f64, N>,
        u_prev: &SVector<f64, N>,
        limited: bool,
    ) {
        self.limited_steps += usize::from(limited);
        let e2 = (tip - tip_d).norm_squared();
        let ev2 = (velocity - velocity_d).norm_squared();
        self.tip_error_sq += e2;
        self.peak_tip_error = self.peak_tip_error.max(e2.sqrt());
        self.tip_velocity_error_sq += ev2;
        if in_hold {
            self.hold_steps += 1;
            self.hold_velocity_error_sq += ev2;
            self.hold_error_sq += e2;
        }
        self.joint_error_sq += joint_error.norm_squared();
        self.torque_sq += u.norm_squared();
        if self.steps > 0 {
            self.increment_sq += (u - u_prev).norm_squared();
        }
        self.peak_torque = self.peak_torque.max(u.amax());
        self.steps += 1;
    }

    /// The metrics. One over no periods is undefined and NaN, never a perfect 0: every
    /// metric of a trial with no period (one that diverged at t = 0, a controller not stepped
    /// yet), the hold metrics of a trial that stopped before its hold phase (or has none),
    /// the torque increment of a single period.
    pub fn finish(&self, status: TrialStatus, stored_cells: usize, weight_norm: f64) -> TrialMetrics {
        let mean = |sum: f64, n: usize| if n == 0 { f64::NAN } else { (sum / n as f64).sqrt() };
        let peak = |x: f64| if self.steps == 0 { f64::NAN } else { x };
        TrialMetrics {
            status,
            steps: self.steps,
            rms_tip_error: mean(self.tip_error_sq, self.steps),
            peak_tip_error: peak(self.peak_tip_error),
            rms_tip_velocity_error: mean(self.tip_velocity_error_sq, self.steps),
            residual_vibration: mean(self.hold_velocity_error_sq, self.hold_steps),
            hold_rms_tip_error: mean(self.hold_error_sq, self.hold_steps),
            rms_joint_error: mean(self.joint_error_sq, self.steps),
            rms_torque: mean(self.torque_sq, self.steps),
            rms_torque_increment: mean(self.increment_sq, self.steps.saturating_sub(1)),
            peak_torque: peak(self.peak_torque),
            saturated_fraction: if self.steps == 0 { f64::NAN } else { self.limited_steps as f64 / self.steps as f64 },
            stored_cells,
            // Saturated so that metrics stay finite (and checkpoints encodable) whatever happened.
            weight_norm: weight_norm.min(f64::MAX),
        }
    }
}

/// One numeric field of [`TrialMetrics`], described for tables, files and bindings.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MetricField {
    /// The field's name.
    pub name: &'static str,
    /// Its name in plots and tables ("RMS tip error").
    pub display: &'static str,
    /// Its SI unit ("" for a pure number).
    pub unit: &'static str,
    /// Whether it counts something (an integer) rather than measures it.
    pub count: bool,
}

/// A metric's value: a count or a real number.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MetricValue {
    /// Periods, cells.
    Count(usize),
    /// Everything measured.
    Real(f64),
}

impl TrialMetrics {
    /// Every numeric metric, in the order tables and files list them: the one list the
    /// binding and Python read (a field added to [`TrialMetrics`] goes here too, with its
    /// value in [`values`](Self::values); a test checks that none is missing).
    pub const FIELDS: [MetricField; 13] = {
        const fn real(name: &'static str, display: &'static str, unit: &'static str) -> MetricField {
            MetricField { name, display, unit, count: false }
        }
        const fn count(name: &'static str, display: &'static str, unit: &'static str) -> MetricField {
            MetricField { name, display, unit, count: true }
        }
        [
            real("rms_tip_error", "RMS tip error", "m"),
            real("peak_tip_error", "peak tip error", "m"),
            real("rms_tip_velocity_error", "RMS tip velocity error", "m/s"),
            real("residual_vibration", "residual vibration", "m/s"),
            real("hold_rms_tip_error", "RMS tip error while holding", "m"),
            real("rms_joint_error", "RMS joint error", "rad"),
            real("rms_torque", "RMS torque", "N·m"),
            real("rms_torque_increment", "RMS torque increment", "N·m"),
            real("peak_torque", "peak torque", "N·m"),
            real("saturated_fraction", "fraction of periods at a torque limit", ""),
            count("stored_cells", "stored cells", "cells"),
            real("weight_norm", "weight norm", ""),
            count("steps", "control periods", "periods"),
        ]
    };

    /// The values of [`FIELDS`](Self::FIELDS), in that order.
    pub fn values(&self) -> [MetricValue; 13] {
        use MetricValue::{Count, Real};
        [
            Real(self.rms_tip_error),
            Real(self.peak_tip_error),
            Real(self.rms_tip_velocity_error),
            Real(self.residual_vibration),
            Real(self.hold_rms_tip_error),
            Real(self.rms_joint_error),
            Real(self.rms_torque),
            Real(self.rms_torque_increment),
            Real(self.peak_torque),
            Real(self.saturated_fraction),
            Count(self.stored_cells),
            Real(self.weight_norm),
            Count(self.steps),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_name_every_numeric_metric_with_its_value() {
        let m = TrialMetrics {
            status: TrialStatus::Completed,
            steps: 11,
            rms_tip_error: 1.0,
            peak_tip_error: 2.0,
            rms_tip_velocity_error: 3.0,
            residual_vibration: 4.0,
            hold_rms_tip_error: 5.0,
            rms_joint_error: 5.5,
            rms_torque: 6.0,
            rms_torque_increment: 7.0,
            peak_torque: 8.0,
            saturated_fraction: 0.5,
            stored_cells: 9,
            weight_norm: 10.0,
        };
        let json = serde_json::to_value(&m).unwrap();
        let object = json.as_object().unwrap();
        let serialised: Vec<&str> = object.keys().map(String::as_str).filter(|k| *k != "status").collect();
        let mut listed: Vec<&str> = TrialMetrics::FIELDS.iter().map(|f| f.name).collect();
        listed.sort_unstable();
        let mut serialised = serialised;
        serialised.sort_unstable();
        assert_eq!(listed, serialised, "every metric is in FIELDS, once");
        for (field, value) in TrialMetrics::FIELDS.iter().zip(m.values()) {
            let expected = &object[field.name];
            match value {
                MetricValue::Count(n) => assert!(field.count && expected.as_u64() == Some(n as u64), "{}", field.name),
                MetricValue::Real(x) => assert!(!field.count && expected.as_f64() == Some(x), "{}", field.name),
            }
        }
    }
}
