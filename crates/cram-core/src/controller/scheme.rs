//! Table II: the schemes A–E are presets of independent modifications, not five controllers.

use serde::{Deserialize, Serialize};

/// The performance modifications of Sections 2.3 and 3.2, each independent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Modifications {
    /// Optimal control factor `s_i` of (84) on the network terms.
    pub optimal_factor: bool,
    /// On-line, direct learning: the `η‖z_i‖Γ'_iᵀr_i` term of the weight update (88).
    pub online_learning: bool,
    /// Modelling-error robust term `‖r_i‖z_i/(‖z_i‖ + ε)` in the (virtual) controls (85)–(87).
    pub robust_term: bool,
    /// Leakage toward `α_i` (the mean of the active weights) instead of toward zero in (88).
    pub alpha_leakage: bool,
    /// Ours, not the paper's: the robust terms' gain `‖r_i‖/(‖z_i‖ + ε)` is capped at
    /// `robust_gain_limit[i]` by widening the boundary layer, `‖r_i‖z_i/(‖z_i‖ + ε + ‖r_i‖/k_i)`,
    /// so the term stays inside the stability bound of a zero-order hold at the control period.
    pub gain_limited_robust: bool,
    /// Ours: `r3` compares the network with the torque the controller applied minus its own
    /// robust part, so the robust term no longer feeds its own gain (which winds it up).
    pub robust_free_torque_error: bool,
    /// Ours: the backward differences `ẋ2` and `ẋ3*` pass through a first-order low-pass of time
    /// constant `difference_filter`, so a jump in a virtual control is not amplified by 1/h.
    pub filtered_differences: bool,
    /// Ours: the robust gains `‖r_i‖` pass through a first-order low-pass of time constant
    /// `robust_filter` before they multiply `z_i`.
    pub filtered_robust_gain: bool,
    /// Ours: the optimal factor ramps over the cosine between `z_i` and `Γ_iŵ_i`
    /// (`−factor_width < cos ≤ 0`) instead of over `z_iᵀΓ_iŵ_i` with a tiny γ_i, so it turns the
    /// network term on and off gradually, whatever the scale of `z_i`. On a one-joint arm,
    /// where that cosine is only the sign of `z_iΓ_iŵ_i` and the ramp a switch, it keeps the
    /// network term on (factor 1).
    pub smooth_factor: bool,
    /// Ours, anti-windup: `r3` compares the network with the torque the actuator applied (as
    /// the trial loop reports it) rather than the one commanded, so a saturated command does
    /// not teach Γ3 a torque the plant never received.
    #[serde(default)]
    pub applied_torque_error: bool,
    /// Ours: the torque's robust term only uses the headroom the rest of the torque leaves
    /// under the actuator's torque limit L: with `u = u_n − robust`, `−(L − u_n)⁺ ≤ robust ≤ (L + u_n)⁺` per joint, so it
    /// never drives the command into saturation (no effect without a limit).
    #[serde(default)]
    pub limited_robust_torque: bool,
}

/// The labelled schemes of Table II.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, schemars::JsonSchema)]
pub enum Scheme {
    /// Unmodified: (66)–(68) with the e-modification update (69).
    A,
    /// A with the optimal factor.
    B,
    /// B with on-line learning.
    C,
    /// C with the robust term.
    D,
    /// D with leakage toward α: the full (85)–(88).
    E,
    /// Ours, not the paper's: E with the smooth-torque modifications (gain-limited robust
    /// terms, a robust-free torque error, filtered differences and robust gains, a smooth
    /// optimal factor), which keep E's tracking without its chatter, and anti-windup under a
    /// torque limit (the applied torque in `r3`, the robust term inside the limit's headroom).
    F,
}

impl Scheme {
    /// All schemes: the paper's A–E in its order, then ours.
    pub const ALL: [Scheme; 6] = [Scheme::A, Scheme::B, Scheme::C, Scheme::D, Scheme::E, Scheme::F];

    /// The schemes of the paper's Table II.
    pub const PAPER: [Scheme; 5] = [Scheme::A, Scheme::B, Scheme::C, Scheme::D, Scheme::E];

    /// Whether the scheme is the paper's (A–E) rather than ours.
    pub fn is_paper(self) -> bool {
        self != Scheme::F
    }

    /// The modifications this scheme switches on.
    pub fn modifications(self) -> Modifications {
        let rank = self as u8;
        Modifications {
            optimal_factor: rank >= Scheme::B as u8,
            online_learning: rank >= Scheme::C as u8,
            robust_term: rank >= Scheme::D as u8,
            alpha_leakage: rank >= Scheme::E as u8,
            gain_limited_robust: rank >= Scheme::F as u8,
            robust_free_torque_error: rank >= Scheme::F as u8,
            filtered_differences: rank >= Scheme::F as u8,
            filtered_robust_gain: rank >= Scheme::F as u8,
            smooth_factor: rank >= Scheme::F as u8,
            applied_torque_error: rank >= Scheme::F as u8,
            limited_robust_torque: rank >= Scheme::F as u8,
        }
    }

    /// Parse "A" … "F" (case-insensitive).
    pub fn from_label(label: &str) -> Option<Self> {
        match label.trim().to_ascii_uppercase().as_str() {
            "A" => Some(Self::A),
            "B" => Some(Self::B),
            "C" => Some(Self::C),
            "D" => Some(Self::D),
            "E" => Some(Self::E),
            "F" => Some(Self::F),
            _ => None,
        }
    }

    /// The label "A" … "F".
    pub fn label(self) -> &'static str {
        ["A", "B", "C", "D", "E", "F"][self as usize]
    }
}
