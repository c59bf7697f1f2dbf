//! The simulated hardware between controller and plant: motors that saturate, slew at a
//! limited rate and stop pushing at their speed limit, sensors with noise, encoder quantisation and delay, and a payload that
//! changes during the trial (the caught object). Every field defaults to the ideal hardware
//! of the paper's simulation, so a config without these sections runs exactly as before.

use nalgebra::SVector;
use serde::{Deserialize, Serialize};

use crate::validate::{self, ValueError};

/// Longest measurement delay a trial may simulate, in control periods (the delay line lives
/// on the stack of the trial loop).
pub const MAX_DELAY: usize = 64;

/// What the motors can deliver.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ActuatorConfig {
    /// Largest |u| per joint, N·m: one value for every joint or one per joint; empty for
    /// unlimited. The commanded torque is clipped to it before it reaches the plant.
    pub torque_limit: Vec<f64>,
    /// Largest |du/dt| per joint, N·m/s: one value or one per joint; empty for unlimited.
    /// Applied before the torque limit, against the torque applied in the previous period.
    pub rate_limit: Vec<f64>,
    /// Largest motor speed |φ̇| per joint, rad/s on the link side of the gear: one value or
    /// one per joint; empty for unlimited. A motor at or past it gets no torque that would
    /// turn it faster (a drive's speed limiter); torque that slows it stays available.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub speed_limit: Vec<f64>,
}

/// Standard deviations of the white Gaussian noise added to each measured signal (0: none).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct SignalNoise {
    /// On the link angles θ, rad.
    pub theta: f64,
    /// On the link rates θ̇, rad/s.
    pub theta_dot: f64,
    /// On the motor angles φ, rad (elastic arm only).
    pub phi: f64,
    /// On the motor rates φ̇, rad/s (elastic arm only).
    pub phi_dot: f64,
}

/// Encoder resolution of the angle measurements (0: continuous).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Quantization {
    /// Step of the link-angle encoders, rad.
    pub theta: f64,
    /// Step of the motor-angle encoders, rad (elastic arm only).
    pub phi: f64,
}

/// What the controller measures of the plant's state.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct SensorConfig {
    /// Seed of the noise. Trial `k` of a learner draws from its own stream of this seed (and
    /// of `realization.index` when it is not 0), so the same seed gives the same bits, also
    /// when a run is resumed from a checkpoint.
    pub seed: u64,
    /// Noise per signal.
    pub noise: SignalNoise,
    /// Encoder quantisation, applied after the noise.
    pub quantization: Quantization,
    /// Control periods between a measurement and the control period that uses it (at most
    /// [`MAX_DELAY`]); the first periods of a trial see the initial state.
    pub delay: usize,
}

/// When the payload is picked up.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum PayloadTime {
    /// At the trajectory's stop command (the catch of the catching task).
    #[default]
    Stop,
    /// At this time, s.
    Time(f64),
}

/// A point mass added to the tip of the last link during the trial. The model-based
/// controller keeps its own model, so a payload is also a model mismatch.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct PayloadConfig {
    /// Added tip mass, kg (0: no payload).
    pub mass: f64,
    /// When it is added: `"stop"` or `{ time = 5.0 }`.
    pub at: PayloadTime,
}

impl ActuatorConfig {
    /// Reject negative, non-finite or wrongly sized limits, naming the field.
    pub fn validate(&self, joints: usize) -> Result<(), ValueError> {
        per_joint("actuator.torque_limit", &self.torque_limit, joints)?;
        per_joint("actuator.rate_limit", &self.rate_limit, joints)?;
        per_joint("actuator.speed_limit", &self.speed_limit, joints)?;
        Ok(())
    }
}

impl SensorConfig {
    /// Reject negative or non-finite noise and steps, or a delay past [`MAX_DELAY`].
    pub fn validate(&self) -> Result<(), ValueError> {
        let n = &self.noise;
        validate::non_negative("sensors.noise.theta", n.theta)?;
        validate::non_negative("sensors.noise.theta_dot", n.theta_dot)?;
        validate::non_negative("sensors.noise.phi", n.phi)?;
        validate::non_negative("sensors.noise.phi_dot", n.phi_dot)?;
        validate::non_negative("sensors.quantization.theta", self.quantization.theta)?;
        validate::non_negative("sensors.quantization.phi", self.quantization.phi)?;
        validate::within("sensors.delay", self.delay as f64, 0.0, MAX_DELAY as f64)?;
        Ok(())
    }

    /// Whether measurements equal the state.
    pub fn is_ideal(&self) -> bool {
        self.noise == SignalNoise::default() && self.quantization == Quantization::default() && self.delay == 0
    }
}

/// Which realization of a chaotic experiment a run is. Realizations differ only by a seeded
/// perturbation of every trial's initial state, far below any sensor's resolution, so their
/// spread measures how much a result depends on the last bits (of the initial state, of an
/// evaluation order, of a round-off) rather than on the controller.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct RealizationConfig {
    /// Which realization: 0 starts every trial from the exact initial state (a single run's
    /// bits); k ≥ 1 adds a perturbation drawn from its own stream of `seed`, and draws its
    /// sensor noise from streams of its own.
    pub index: u64,
    /// Seed of the perturbations: trial `j` of realization `k` draws from a stream of
    /// `(seed, k, j)`, so a realization is reproducible and independent of the others.
    pub seed: u64,
    /// Standard deviation of the perturbation added to every component of the initial state
    /// (rad, rad/s; at most 1e-6), far below any encoder's resolution.
    pub size: f64,
}

impl Default for RealizationConfig {
    fn default() -> Self {
        Self { index: 0, seed: 0, size: 1e-12 }
    }
}

impl RealizationConfig {
    /// Reject a negative, non-finite or larger-than-1e-6 size.
    pub fn validate(&self) -> Result<(), ValueError> {
        validate::within("realization.size", self.size, 0.0, 1e-6).map(|_| ())
    }

    /// Whether trials start from the exact initial state.
    pub fn is_exact(&self) -> bool {
        self.index == 0 || self.size == 0.0
    }

    /// The normal deviates of the perturbation of trial `trial` (0-based).
    pub(crate) fn stream(&self, trial: usize) -> Gaussian {
        let mut mix = SplitMix64(
            self.seed
                ^ self.index.wrapping_mul(0x9E6C_63D0_676A_9A99)
                ^ (trial as u64).wrapping_mul(0xD1B5_4A32_D192_ED03),
        );
        // Two rounds, so nearby (index, trial) pairs start far apart.
        mix.next_u64();
        Gaussian { rng: SplitMix64(mix.next_u64()), spare: None }
    }
}

impl PayloadConfig {
    /// Reject a negative or non-finite mass or time.
    pub fn validate(&self) -> Result<(), ValueError> {
        validate::non_negative("payload.mass", self.mass)?;
        if let PayloadTime::Time(t) = self.at {
            validate::finite("payload.at.time", t)?;
        }
        Ok(())
    }
}

/// A per-joint list is empty, one value, or one value per joint, each > 0.
fn per_joint(field: &'static str, values: &[f64], joints: usize) -> Result<(), ValueError> {
    if !(values.is_empty() || values.len() == 1 || values.len() == joints) {
        return Err(ValueError::Length { field, expected: joints, got: values.len() });
    }
    for &v in values {
        validate::positive(field, v)?;
    }
    Ok(())
}

/// A per-joint list (empty, one value, or one per joint) as a vector, `f64::INFINITY` where
/// unlimited.
pub(crate) fn limits<const N: usize>(values: &[f64]) -> SVector<f64, N> {
    match values {
        [] => SVector::repeat(f64::INFINITY),
        [v] => SVector::repeat(*v),
        v => SVector::from_fn(|i, _| v[i]),
    }
}

/// The actuator of one trial: limits as vectors, ready for the loop.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Actuator<const N: usize> {
    torque: SVector<f64, N>,
    /// Largest change per control period, N·m.
    step: SVector<f64, N>,
    /// Motor speed past which no torque pushes further, rad/s.
    speed: SVector<f64, N>,
}

impl<const N: usize> Actuator<N> {
    pub fn new(config: &ActuatorConfig, h: f64) -> Self {
        Self {
            torque: limits(&config.torque_limit),
            step: limits::<N>(&config.rate_limit) * h,
            speed: limits(&config.speed_limit),
        }
    }

    /// The torque limit per joint, N·m (`f64::INFINITY` where none).
    #[inline]
    pub fn torque_limit(&self) -> &SVector<f64, N> {
        &self.torque
    }

    /// The torque the motors apply for the command `u`, given what they applied last period
    /// and the motors' speed `motor_rate` (rad/s); and whether any limit acted.
    #[inline]
    pub fn apply(
        &self,
        u: &SVector<f64, N>,
        previous: &SVector<f64, N>,
        motor_rate: &SVector<f64, N>,
    ) -> (SVector<f64, N>, bool) {
        let slewed =
            SVector::<f64, N>::from_fn(|i, _| u[i].clamp(previous[i] - self.step[i], previous[i] + self.step[i]));
        let applied = SVector::<f64, N>::from_fn(|i, _| {
            let clipped = slewed[i].clamp(-self.torque[i], self.torque[i]);
            // At the speed limit only torque against the motion passes (unlimited: never).
            if motor_rate[i] >= self.speed[i] && self.speed[i].is_finite() {
                clipped.min(0.0)
            } else if motor_rate[i] <= -self.speed[i] && self.speed[i].is_finite() {
                clipped.max(0.0)
            } else {
                clipped
            }
        });
        let limited = applied != *u;
        (applied, limited)
    }
}

/// Which measured signal a state component is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Signal {
    /// A link angle.
    Theta,
    /// A link rate.
    ThetaDot,
    /// A motor angle.
    Phi,
    /// A motor rate.
    PhiDot,
}

/// SplitMix64: a small, fixed, documented generator, so noise streams are stable across
/// platforms and releases.
#[derive(Debug, Clone, Copy)]
struct SplitMix64(u64);

impl SplitMix64 {
    #[inline]
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in (0, 1]: never 0, so its logarithm is finite.
    #[inline]
    fn next_open(&mut self) -> f64 {
        ((self.next_u64() >> 11) + 1) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

/// Standard normal deviates from a [`SplitMix64`] stream (Box–Muller).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Gaussian {
    rng: SplitMix64,
    /// The second normal deviate of the last Box–Muller pair.
    spare: Option<f64>,
}

impl Gaussian {
    /// A standard normal deviate.
    #[inline]
    pub fn next(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        let radius = (-2.0 * self.rng.next_open().ln()).sqrt();
        let angle = std::f64::consts::TAU * self.rng.next_open();
        self.spare = Some(radius * angle.sin());
        radius * angle.cos()
    }
}

/// The sensors of one trial: noise generator, quantisation and delay line.
#[derive(Debug, Clone)]
pub(crate) struct Sensors {
    config: SensorConfig,
    normal: Gaussian,
}

impl Sensors {
    /// The sensors of trial `trial` (0-based) of realization `realization` of a learner.
    pub fn new(config: &SensorConfig, trial: usize, realization: u64) -> Self {
        // Each trial's stream starts from the seed mixed with the trial number, and for a
        // realization k ≥ 1 with k too: encoders round a 1e-12 perturbation away, so the
        // realizations of a run on noisy sensors differ by their noise (realization 0 keeps
        // the single run's streams).
        let seed = config.seed ^ realization.wrapping_mul(0x9E6C_63D0_676A_9A99).rotate_left(17);
        let mut mix = SplitMix64(seed ^ (trial as u64).wrapping_mul(0xD1B5_4A32_D192_ED03));
        let rng = SplitMix64(mix.next_u64());
        Self { config: *config, normal: Gaussian { rng, spare: None } }
    }

    /// A standard normal deviate.
    #[inline]
    fn normal(&mut self) -> f64 {
        self.normal.next()
    }

    /// One measured value of `signal`: value plus noise, then quantised. Signals without noise
    /// draw no deviate, so enabling noise on one signal leaves the others' bits alone.
    #[inline]
    pub fn measure(&mut self, signal: Signal, value: f64) -> f64 {
        let (sigma, step) = match signal {
            Signal::Theta => (self.config.noise.theta, self.config.quantization.theta),
            Signal::ThetaDot => (self.config.noise.theta_dot, 0.0),
            Signal::Phi => (self.config.noise.phi, self.config.quantization.phi),
            Signal::PhiDot => (self.config.noise.phi_dot, 0.0),
        };
        let noisy = if sigma > 0.0 { value + sigma * self.normal() } else { value };
        if step > 0.0 {
            step * (noisy / step).round()
        } else {
            noisy
        }
    }
}

/// A delay line of measurements: `push` the newest, read the one `delay` periods old.
#[derive(Debug, Clone, Copy)]
pub(crate) struct DelayLine<S: Copy> {
    buffer: [S; MAX_DELAY + 1],
    delay: usize,
    /// Measurements pushed so far.
    count: usize,
}

impl<S: Copy> DelayLine<S> {
    /// A line whose every slot holds `initial`.
    pub fn new(initial: S, delay: usize) -> Self {
        Self { buffer: [initial; MAX_DELAY + 1], delay: delay.min(MAX_DELAY), count: 0 }
    }

    /// Store the newest measurement and return the one the controller sees now.
    #[inline]
    pub fn push(&mut self, measurement: S) -> S {
        let len = self.buffer.len();
        self.buffer[self.count % len] = measurement;
        self.count += 1;
        let newest = self.count - 1;
        self.buffer[newest.saturating_sub(self.delay) % len]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delay_line_returns_the_measurement_delay_periods_old() {
        let mut line = DelayLine::new(-1.0, 3);
        let seen: Vec<f64> = (0..8).map(|k| line.push(k as f64)).collect();
        assert_eq!(seen, [0.0, 0.0, 0.0, 0.0, 1.0, 2.0, 3.0, 4.0]);
        let mut none = DelayLine::new(0.0, 0);
        assert_eq!(none.push(5.0), 5.0);
        let mut longest = DelayLine::new(0.0, MAX_DELAY);
        let last = (0..200).map(|k| longest.push(k as f64)).last().unwrap();
        assert_eq!(last, (199 - MAX_DELAY) as f64);
    }

    #[test]
    fn noise_has_the_configured_spread_and_quantisation_its_step() {
        let config = SensorConfig {
            noise: SignalNoise { theta_dot: 0.5, ..Default::default() },
            quantization: Quantization { theta: 0.01, phi: 0.0 },
            ..Default::default()
        };
        let mut sensors = Sensors::new(&config, 0, 0);
        let samples: Vec<f64> = (0..20000).map(|_| sensors.measure(Signal::ThetaDot, 1.0)).collect();
        let mean = samples.iter().sum::<f64>() / samples.len() as f64;
        let sd = (samples.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / samples.len() as f64).sqrt();
        assert!((mean - 1.0).abs() < 0.02 && (sd - 0.5).abs() < 0.02, "mean {mean}, sd {sd}");
        let q = sensors.measure(Signal::Theta, 0.123456);
        assert!((q - 0.12).abs() < 1e-12, "{q}");
        assert_eq!(sensors.measure(Signal::Phi, 0.123456), 0.123456, "no noise, no step: untouched");
        let other = Sensors::new(&config, 1, 0).measure(Signal::ThetaDot, 1.0);
        let realization = Sensors::new(&config, 0, 2).measure(Signal::ThetaDot, 1.0);
        assert_ne!(realization, samples[0], "each realization has its own stream");
        assert_ne!(other, samples[0], "each trial has its own stream");
    }

    /// The perturbation streams of different realizations and trials are uncorrelated: a
    /// stream that ignored the index or the trial (realizations not independent) fails here.
    #[test]
    fn realization_streams_are_independent_and_reproducible() {
        let draw = |index: u64, trial: usize| -> Vec<f64> {
            let mut g = RealizationConfig { index, seed: 7, size: 1e-12 }.stream(trial);
            (0..4000).map(|_| g.next()).collect()
        };
        let corr = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>() / a.len() as f64;
        let base = draw(1, 0);
        assert_eq!(base, draw(1, 0), "the same realization and trial, the same deviates");
        assert!((corr(&base, &base) - 1.0).abs() < 0.06, "unit variance");
        for other in [draw(2, 0), draw(3, 0), draw(1, 1), draw(2, 1)] {
            // 4000 samples: |corr| of independent streams is ~0.016 (3σ = 0.047).
            assert!(corr(&base, &other).abs() < 0.06, "{}", corr(&base, &other));
        }
        let other_seed: Vec<f64> = {
            let mut g = RealizationConfig { index: 1, seed: 8, size: 1e-12 }.stream(0);
            (0..4000).map(|_| g.next()).collect()
        };
        assert!(corr(&base, &other_seed).abs() < 0.06);
        assert!(RealizationConfig::default().is_exact());
        assert!(!RealizationConfig { index: 1, ..Default::default() }.is_exact());
        assert!(RealizationConfig { size: 1e-3, ..Default::default() }.validate().is_err());
    }

    #[test]
    fn actuator_slews_then_saturates() {
        let config = ActuatorConfig { torque_limit: vec![10.0, 1.0], rate_limit: vec![1000.0], ..Default::default() };
        let actuator = Actuator::<2>::new(&config, 1e-3);
        let still = SVector::zeros();
        let apply =
            |u: [f64; 2], previous: [f64; 2]| actuator.apply(&SVector::from(u), &SVector::from(previous), &still);
        let (u, limited) = apply([5.0, 0.5], [0.0, 0.0]);
        assert_eq!(u, SVector::from([1.0, 0.5]));
        assert!(limited);
        let (u, limited) = apply([20.0, -3.0], [9.5, -0.5]);
        assert_eq!(u, SVector::from([10.0, -1.0]));
        assert!(limited);
        let (u, limited) = apply([9.9, 0.1], [9.5, 0.0]);
        assert_eq!(u, SVector::from([9.9, 0.1]));
        assert!(!limited);
    }

    #[test]
    fn a_motor_at_its_speed_limit_gets_only_braking_torque() {
        let config = ActuatorConfig { torque_limit: vec![10.0], speed_limit: vec![2.0, 3.0], ..Default::default() };
        let actuator = Actuator::<2>::new(&config, 1e-3);
        let apply =
            |u: [f64; 2], rate: [f64; 2]| actuator.apply(&SVector::from(u), &SVector::zeros(), &SVector::from(rate));
        // Below the limits: the torque passes (clipped at 10 N·m).
        assert_eq!(apply([4.0, -20.0], [1.9, -2.9]), (SVector::from([4.0, -10.0]), true));
        assert_eq!(apply([4.0, -5.0], [1.9, -2.9]), (SVector::from([4.0, -5.0]), false));
        // At or past them: no torque along the motion, all the torque against it.
        assert_eq!(apply([4.0, -5.0], [2.0, -3.5]), (SVector::from([0.0, 0.0]), true));
        assert_eq!(apply([-4.0, 5.0], [2.5, -3.0]), (SVector::from([-4.0, 5.0]), false));
        // Unlimited: never, even at an infinite rate.
        let free = Actuator::<1>::new(&ActuatorConfig::default(), 1e-3);
        let fast = SVector::from([f64::INFINITY]);
        assert_eq!(free.apply(&SVector::from([4.0]), &SVector::zeros(), &fast), (SVector::from([4.0]), false));
        let bad = ActuatorConfig { speed_limit: vec![1.0, 2.0, 3.0], ..Default::default() };
        assert!(bad.validate(2).unwrap_err().to_string().contains("actuator.speed_limit"));
    }
}
