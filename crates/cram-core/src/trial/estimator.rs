//! State estimators for position-only sensing: the controller needs link and motor rates,
//! encoders give quantised, noisy and delayed angles. Each angle channel (every link angle θ_i
//! and motor angle φ_i) is estimated on its own as position, rate and acceleration, and the
//! estimate is predicted over the measurement delay, so the controller sees the estimated
//! state of the present period in place of the measurement.
//!
//! Three established kinds:
//! - **Kalman filter** on the kinematic model of a joint: the constant-acceleration model
//!   driven by white jerk of spectral density `q` (Bar-Shalom, Li and Kirubarajan,
//!   *Estimation with Applications to Tracking and Navigation*, Wiley 2001, §6.2.3 and
//!   §6.3.3), with the measurement variance of the encoder (its noise plus the quantisation
//!   step²/12 of a uniform rounding error, Widrow and Kollár, *Quantization Noise*, 2008).
//! - **Levant's robust exact differentiator** of second order, in its non-recursive form
//!   with the parameters λ = (1.1, 1.5, 2) (Levant, "Higher-order sliding modes,
//!   differentiation and output-feedback control", Int. J. Control 76(9–10), 2003;
//!   "Homogeneity approach to high-order sliding mode design", Automatica 41(5), 2005),
//!   integrated by explicit Euler over the period.
//! - **Model-based observer** on the arm's own model: a Luenberger observer (Luenberger,
//!   "Observing the state of a linear system", IEEE Trans. Military Electronics 8(2), 1964)
//!   whose prediction integrates the nominal arm (without a payload) under the torque the
//!   actuator applied, corrected by each angle's innovation against the prediction of the
//!   measured period with gains `2ω h` (angle) and `ω² h` (rate): the error dynamics of a
//!   critically damped pair at −ω where the model is right. The model carries the fast elastic
//!   motion, so ω can be low and the encoders' noise is filtered hard.
//! - **High-gain observer** of third order with its three poles at −ω (gains 3ω, 3ω², ω³;
//!   Khalil and Praly, "High-gain observers in nonlinear feedback control", Int. J. Robust
//!   Nonlinear Control 24(6), 2014), integrated by explicit Euler over the period.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use super::hardware::DelayLine;
use super::{Arm, SensorConfig, Signal};
use crate::validate::{self, ValueError};

/// The Kalman filter on the constant-acceleration model of each joint.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct KalmanConfig {
    /// Spectral density q of the white jerk that drives the model, rad²/s⁵: larger follows
    /// faster motion, smaller smooths more (the filter's bandwidth is about (q/R)^(1/6) rad/s,
    /// R the measurement variance).
    pub process_noise: f64,
    /// Standard deviation of an angle measurement, rad; 0 takes it from the sensor model
    /// (noise² + step²/12 of each signal).
    pub measurement_noise: f64,
    /// Predict the estimate over the sensors' delay, so it stands for the present period.
    pub predict: bool,
}

impl Default for KalmanConfig {
    fn default() -> Self {
        Self { process_noise: 1e4, measurement_noise: 0.0, predict: true }
    }
}

/// Levant's second-order robust exact differentiator.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct LevantConfig {
    /// Bound L on |d³θ/dt³| of the signal (the differentiator is exact for any signal within
    /// it), rad/s³.
    pub lipschitz: f64,
    /// Predict the estimate over the sensors' delay, so it stands for the present period.
    pub predict: bool,
}

impl Default for LevantConfig {
    fn default() -> Self {
        Self { lipschitz: 1e3, predict: true }
    }
}

/// The linear high-gain observer with a triple pole.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct HighGainConfig {
    /// The observer's poles are all at −bandwidth, rad/s (bandwidth × period at most 0.5,
    /// for the Euler step to stay accurate).
    pub bandwidth: f64,
    /// Predict the estimate over the sensors' delay, so it stands for the present period.
    pub predict: bool,
}

impl Default for HighGainConfig {
    fn default() -> Self {
        Self { bandwidth: 200.0, predict: true }
    }
}

/// The observer on the arm's model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ModelObserverConfig {
    /// Natural frequency ω of the correction, rad/s (ω × period at most 0.5): the estimate
    /// error of a right model decays like a critically damped pair at −ω.
    pub bandwidth: f64,
}

impl Default for ModelObserverConfig {
    fn default() -> Self {
        Self { bandwidth: 20.0 }
    }
}

/// How the state the controller sees is made from the measurements.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum EstimatorConfig {
    /// None: the controller sees the measurements as the sensors give them, rates included.
    #[default]
    None,
    /// Position-only sensing, a Kalman filter per angle on the constant-acceleration model.
    Kalman(KalmanConfig),
    /// Position-only sensing, Levant's robust exact differentiator per angle.
    Levant(LevantConfig),
    /// Position-only sensing, a high-gain observer per angle.
    HighGain(HighGainConfig),
    /// Position-only sensing, an observer on the arm's model driven by the applied torque.
    Model(ModelObserverConfig),
}

impl EstimatorConfig {
    /// Whether an estimator replaces the measured rates.
    pub fn is_none(&self) -> bool {
        matches!(self, Self::None)
    }

    /// Reject non-positive or non-finite parameters, naming the field; `period` is the
    /// control period.
    pub fn validate(&self, period: f64) -> Result<(), ValueError> {
        match self {
            Self::None => {}
            Self::Kalman(k) => {
                validate::positive("estimator.process_noise", k.process_noise)?;
                validate::non_negative("estimator.measurement_noise", k.measurement_noise)?;
            }
            Self::Levant(l) => {
                validate::positive("estimator.lipschitz", l.lipschitz)?;
            }
            Self::HighGain(HighGainConfig { bandwidth, .. }) | Self::Model(ModelObserverConfig { bandwidth }) => {
                validate::within("estimator.bandwidth", *bandwidth, f64::MIN_POSITIVE, 0.5 / period)?;
            }
        }
        Ok(())
    }
}

/// What every channel of one estimator shares: the kind and its constants.
#[derive(Debug, Clone, Copy)]
enum Law {
    Kalman {
        /// State transition over one period.
        f: Matrix3<f64>,
        /// Process noise covariance over one period.
        q: Matrix3<f64>,
        /// Measurement variance of link and motor angles.
        r: [f64; 2],
    },
    Levant {
        /// `λ2 L^(1/3)`, `λ1 L^(2/3)`, `λ0 L`.
        k: [f64; 3],
    },
    HighGain {
        /// `3ω`, `3ω²`, `ω³`.
        k: [f64; 3],
    },
}

/// One angle's estimate: position, rate, acceleration (and the Kalman covariance).
#[derive(Debug, Clone, Copy)]
struct Channel {
    x: Vector3<f64>,
    p: Matrix3<f64>,
    started: bool,
}

impl Channel {
    const NEW: Self = Self {
        x: Vector3::new(0.0, 0.0, 0.0),
        p: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        started: false,
    };

    /// Take in the measurement `y` of this period (measurement variance `r` for Kalman).
    #[inline]
    fn update(&mut self, law: &Law, y: f64, r: f64, h: f64) {
        if !self.started {
            // Trials start at rest: the first measurement is the position, rate and
            // acceleration are zero, known to the precision of the measurement.
            self.x = Vector3::new(y, 0.0, 0.0);
            self.p = Matrix3::from_diagonal(&Vector3::new(r, 0.0, 0.0));
            self.started = true;
            return;
        }
        match *law {
            Law::Kalman { f, q, .. } => {
                let x = f * self.x;
                let p = f * self.p * f.transpose() + q;
                let s = p[(0, 0)] + r;
                let gain = p.column(0) / s;
                self.x = x + gain * (y - x[0]);
                let p = p - gain * p.row(0);
                // Symmetric against round-off.
                self.p = (p + p.transpose()) * 0.5;
            }
            Law::Levant { k } => {
                let sigma = self.x[0] - y;
                let (a, s) = (sigma.abs(), sigma.signum() * f64::from(u8::from(sigma != 0.0)));
                let v0 = -k[0] * a.cbrt() * a.cbrt() * s + self.x[1];
                let v1 = -k[1] * a.cbrt() * s + self.x[2];
                let v2 = -k[2] * s;
                self.x += Vector3::new(v0, v1, v2) * h;
            }
            Law::HighGain { k } => {
                let e = y - self.x[0];
                let v0 = self.x[1] + k[0] * e;
                let v1 = self.x[2] + k[1] * e;
                let v2 = k[2] * e;
                self.x += Vector3::new(v0, v1, v2) * h;
            }
        }
    }

    /// Position and rate predicted `tau` seconds past the estimate.
    #[inline]
    fn predicted(&self, tau: f64) -> (f64, f64) {
        let [p, v, a] = [self.x[0], self.x[1], self.x[2]];
        (p + v * tau + 0.5 * a * tau * tau, v + a * tau)
    }
}

/// The estimator of one trial: a channel per link and motor angle.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Estimator<const N: usize> {
    law: Law,
    /// Control period, s.
    h: f64,
    /// How far the estimate is predicted, s.
    tau: f64,
    theta: [Channel; N],
    phi: [Channel; N],
}

impl<const N: usize> Estimator<N> {
    /// The estimator `config` asks for, at period `h` behind sensors `sensors`; `None` for
    /// none.
    pub fn new(config: &EstimatorConfig, sensors: &SensorConfig, h: f64) -> Option<Self> {
        let variance = |noise: f64, step: f64| noise * noise + step * step / 12.0;
        let measured = [
            variance(sensors.noise.theta, sensors.quantization.theta),
            variance(sensors.noise.phi, sensors.quantization.phi),
        ];
        let delay = sensors.delay as f64 * h;
        let (law, predict) = match *config {
            EstimatorConfig::None | EstimatorConfig::Model(_) => return None,
            EstimatorConfig::Kalman(k) => {
                let f = Matrix3::new(1.0, h, 0.5 * h * h, 0.0, 1.0, h, 0.0, 0.0, 1.0);
                let (h2, h3) = (h * h, h * h * h);
                let q = Matrix3::new(
                    h3 * h2 / 20.0,
                    h2 * h2 / 8.0,
                    h3 / 6.0,
                    h2 * h2 / 8.0,
                    h3 / 3.0,
                    h2 / 2.0,
                    h3 / 6.0,
                    h2 / 2.0,
                    h,
                ) * k.process_noise;
                // Never a zero variance: a perfect sensor is trusted to the last bits.
                let floor = |v: f64| v.max(1e-24);
                let r = if k.measurement_noise > 0.0 {
                    [k.measurement_noise.powi(2); 2]
                } else {
                    [floor(measured[0]), floor(measured[1])]
                };
                (Law::Kalman { f, q, r }, k.predict)
            }
            EstimatorConfig::Levant(l) => {
                let c = l.lipschitz.cbrt();
                (Law::Levant { k: [2.0 * c, 1.5 * c * c, 1.1 * l.lipschitz] }, l.predict)
            }
            EstimatorConfig::HighGain(g) => {
                let w = g.bandwidth;
                (Law::HighGain { k: [3.0 * w, 3.0 * w * w, w * w * w] }, g.predict)
            }
        };
        let tau = if predict { delay } else { 0.0 };
        Some(Self { law, h, tau, theta: [Channel::NEW; N], phi: [Channel::NEW; N] })
    }

    /// The state the controller sees for the measurement `m` of this period: every angle
    /// estimated from its measured value, every rate from its angle's estimate (the measured
    /// rates are not used). Allocates nothing.
    #[inline]
    pub fn estimate<A: Arm<N>>(&mut self, m: &A::State) -> A::State {
        let (law, h, tau) = (self.law, self.h, self.tau);
        let r = match law {
            Law::Kalman { r, .. } => r,
            _ => [0.0; 2],
        };
        let (theta, phi) = (&mut self.theta, &mut self.phi);
        let mut seen = [0usize; 4];
        A::measured(m, |signal, value| {
            let slot = &mut seen[signal as usize];
            let i = *slot;
            *slot += 1;
            match signal {
                Signal::Theta => {
                    theta[i].update(&law, value, r[0], h);
                    theta[i].predicted(tau).0
                }
                Signal::ThetaDot => theta[i].predicted(tau).1,
                Signal::Phi => {
                    phi[i].update(&law, value, r[1], h);
                    phi[i].predicted(tau).0
                }
                Signal::PhiDot => phi[i].predicted(tau).1,
            }
        })
    }
}

/// The observer on the arm's model of one trial.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ModelObserver<S: Copy> {
    /// The estimate of the present period's state.
    state: S,
    /// Predictions of past periods, to compare a delayed measurement with its own period.
    past: DelayLine<S>,
    /// `2ω h`, `ω² h`.
    gains: [f64; 2],
    started: bool,
}

impl<S: Copy> ModelObserver<S> {
    /// The observer `config` asks for (none unless it is [`EstimatorConfig::Model`]), with the
    /// sensors' delay, at period `h`; `initial` stands in until the first measurement.
    pub fn new(config: &EstimatorConfig, sensors: &SensorConfig, h: f64, initial: S) -> Option<Self> {
        let EstimatorConfig::Model(m) = config else { return None };
        let w = m.bandwidth;
        Some(Self {
            state: initial,
            past: DelayLine::new(initial, sensors.delay),
            gains: [2.0 * w * h, w * w * h],
            started: false,
        })
    }

    /// The estimate for the measurement `m` of this period (taken `delay` periods ago):
    /// each angle and its rate corrected by the angle's innovation against the prediction
    /// of that period; at the first period, the measured angles at rest. Allocates nothing.
    #[inline]
    pub fn estimate<const N: usize, A: Arm<N, State = S>>(&mut self, m: &S) -> S {
        if !self.started {
            self.started = true;
            self.state = A::measured(m, |signal, value| match signal {
                Signal::Theta | Signal::Phi => value,
                Signal::ThetaDot | Signal::PhiDot => 0.0,
            });
        }
        let then = self.past.push(self.state);
        // The innovations, angle by angle, in the order `measured` visits them.
        let mut innovation = [[0.0; N]; 2];
        let mut seen = [0usize; 4];
        let mut predicted_angles = [[0.0; N]; 2];
        A::measured(&then, |signal, value| {
            let slot = &mut seen[signal as usize];
            match signal {
                Signal::Theta => predicted_angles[0][*slot] = value,
                Signal::Phi => predicted_angles[1][*slot] = value,
                _ => {}
            }
            *slot += 1;
            value
        });
        let mut seen = [0usize; 4];
        A::measured(m, |signal, value| {
            let slot = &mut seen[signal as usize];
            match signal {
                Signal::Theta => innovation[0][*slot] = value - predicted_angles[0][*slot],
                Signal::Phi => innovation[1][*slot] = value - predicted_angles[1][*slot],
                _ => {}
            }
            *slot += 1;
            value
        });
        let [gp, gv] = self.gains;
        let mut seen = [0usize; 4];
        self.state = A::measured(&self.state, |signal, value| {
            let slot = &mut seen[signal as usize];
            let i = *slot;
            *slot += 1;
            match signal {
                Signal::Theta => value + gp * innovation[0][i],
                Signal::ThetaDot => value + gv * innovation[0][i],
                Signal::Phi => value + gp * innovation[1][i],
                Signal::PhiDot => value + gv * innovation[1][i],
            }
        });
        self.state
    }

    /// Predict the next period: the nominal arm `arm` under the applied torque `u`.
    #[inline]
    pub fn advance<const N: usize, A: Arm<N, State = S>>(&mut self, arm: &A, u: &nalgebra::SVector<f64, N>, h: f64) {
        arm.advance(&mut self.state, u, h, 1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::ElasticState;
    use crate::trial::{Quantization, SignalNoise};
    use nalgebra::Vector2;

    /// Each kind follows a smooth motion measured by a 2^17-count encoder with one period of
    /// delay: rate errors well under the naive backward difference's.
    #[test]
    fn every_kind_tracks_a_sine_from_quantised_delayed_angles() {
        let h = 1e-3;
        let step = std::f64::consts::TAU / f64::from(1u32 << 17);
        let sensors = SensorConfig {
            quantization: Quantization { theta: step, phi: step },
            noise: SignalNoise::default(),
            delay: 1,
            ..Default::default()
        };
        let kinds = [
            EstimatorConfig::Kalman(KalmanConfig::default()),
            EstimatorConfig::Levant(LevantConfig::default()),
            EstimatorConfig::HighGain(HighGainConfig::default()),
        ];
        let truth = |t: f64| (0.5 * (1.0 - (3.0 * t).cos()), 1.5 * (3.0 * t).sin());
        for kind in kinds {
            let mut est = Estimator::<2>::new(&kind, &sensors, h).unwrap();
            let mut worst: f64 = 0.0;
            let mut naive: f64 = 0.0;
            let mut last_q = 0.0;
            let mut previous = None;
            for k in 0..3000 {
                let t = k as f64 * h;
                // One period of delay: the measurement of t − h.
                let (p, _) = truth((t - h).max(0.0));
                let q = step * (p / step).round();
                if k > 500 {
                    naive = naive.max(((q - last_q) / h - truth(t).1).abs());
                }
                last_q = q;
                let m = ElasticState {
                    theta: Vector2::new(q, -q),
                    theta_dot: Vector2::new(1e9, 1e9),
                    phi: Vector2::new(q, q),
                    phi_dot: Vector2::zeros(),
                };
                let e = est.estimate::<crate::plant::ElasticArm<2>>(&m);
                let (_, v) = truth(t);
                if k > 500 {
                    worst = worst.max((e.theta_dot[0] - v).abs()).max((e.theta_dot[1] + v).abs());
                    worst = worst.max((e.phi_dot[1] - v).abs());
                }
                previous = Some(e);
            }
            assert!(previous.is_some());
            // The backward difference of the quantised, delayed angle is off by up to
            // step/h ≈ 0.048 rad/s plus its lag; every estimator does better.
            assert!(worst < 0.75 * naive, "{kind:?}: worst rate error {worst:.3e} rad/s, naive {naive:.3e}");
        }
    }

    #[test]
    fn no_estimator_is_none_and_bad_parameters_are_named() {
        assert!(Estimator::<2>::new(&EstimatorConfig::None, &SensorConfig::default(), 1e-3).is_none());
        let bad = EstimatorConfig::HighGain(HighGainConfig { bandwidth: 1000.0, predict: true });
        let e = bad.validate(1e-3).unwrap_err().to_string();
        assert!(e.contains("estimator.bandwidth"), "{e}");
        let bad = EstimatorConfig::Kalman(KalmanConfig { process_noise: -1.0, ..Default::default() });
        assert!(bad.validate(1e-3).unwrap_err().to_string().contains("estimator.process_noise"));
    }
}
