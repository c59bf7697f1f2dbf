//! Table II: the schemes A–E are presets of independent modifications, not five controllers.

use serde::{Deserialize, Serialize};

/// The performance modifications of Sections 2.3 and 3.2, each independent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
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
}

/// The labelled schemes of Table II.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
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
}

impl Scheme {
    /// All schemes in the paper's order.
    pub const ALL: [Scheme; 5] = [Scheme::A, Scheme::B, Scheme::C, Scheme::D, Scheme::E];

    /// The modifications this scheme switches on.
    pub fn modifications(self) -> Modifications {
        let rank = self as u8;
        Modifications {
            optimal_factor: rank >= Scheme::B as u8,
            online_learning: rank >= Scheme::C as u8,
            robust_term: rank >= Scheme::D as u8,
            alpha_leakage: rank >= Scheme::E as u8,
        }
    }

    /// Parse "A" … "E" (case-insensitive).
    pub fn from_label(label: &str) -> Option<Self> {
        match label.trim().to_ascii_uppercase().as_str() {
            "A" => Some(Self::A),
            "B" => Some(Self::B),
            "C" => Some(Self::C),
            "D" => Some(Self::D),
            "E" => Some(Self::E),
            _ => None,
        }
    }

    /// The label "A" … "E".
    pub fn label(self) -> &'static str {
        ["A", "B", "C", "D", "E"][self as usize]
    }
}
