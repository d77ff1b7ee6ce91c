//! The neural drive `n(t)`: the normalised firing frequency of eq. (4).

use crate::{ActivationError, SpikeTrain, positive};
use serde::{Deserialize, Serialize};

/// How spike times become a normalised firing frequency.
///
/// Each spike contributes a unit-area alpha kernel `K(s) = s / tau^2 exp(-s / tau)`
/// (causal, continuous, peaking `tau` after the spike), so that a regular
/// train at `f` Hz has mean rate `f`; the rate is averaged over the cells of
/// the group and divided by the reference frequency:
/// `n(t) = sum_k K(t - t_k) / (cells * f_ref)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriveParams {
    /// Reference frequency at which `n = 1`, Hz.
    pub f_ref_hz: f64,
    /// Time constant `tau` of the rate kernel, s.
    pub kernel_tau: f64,
}

impl DriveParams {
    /// Checks both values are positive and finite.
    pub fn validate(&self) -> Result<(), ActivationError> {
        positive("drive.f_ref_hz", self.f_ref_hz)?;
        positive("drive.kernel_tau", self.kernel_tau)
    }
}

/// `n(t)` from the spikes of one or more cells (see [`DriveParams`]).
///
/// Evaluation is O(log spikes) and allocation-free: the kernel sums are kept
/// as running sums at each spike, so `n(t)` needs only the last spike before `t`.
#[derive(Debug, Clone, PartialEq)]
pub struct SpikeDrive {
    /// All spikes of the group, sorted.
    times: Vec<f64>,
    /// `S0_j = sum_{k<=j} exp(-(t_j - t_k)/tau)`.
    s0: Vec<f64>,
    /// `S1_j = sum_{k<=j} (t_j - t_k) exp(-(t_j - t_k)/tau)`.
    s1: Vec<f64>,
    inv_tau: f64,
    /// `1 / (tau^2 cells f_ref)`.
    scale: f64,
}

impl SpikeDrive {
    /// The drive of a group of cells (all cells of one neuron type, say).
    pub fn new(cells: &[&SpikeTrain], params: &DriveParams) -> Result<Self, ActivationError> {
        params.validate()?;
        let mut times: Vec<f64> = cells
            .iter()
            .flat_map(|c| c.times().iter().copied())
            .collect();
        times.sort_by(f64::total_cmp);
        let inv_tau = 1.0 / params.kernel_tau;
        let mut s0 = Vec::with_capacity(times.len());
        let mut s1 = Vec::with_capacity(times.len());
        let (mut a0, mut a1, mut prev) = (0.0f64, 0.0f64, f64::NEG_INFINITY);
        for &t in &times {
            let d = t - prev;
            let decay = if d.is_finite() {
                (-d * inv_tau).exp()
            } else {
                0.0
            };
            let shift = if d.is_finite() { d * a0 } else { 0.0 };
            a1 = decay * (a1 + shift);
            a0 = 1.0 + decay * a0;
            s0.push(a0);
            s1.push(a1);
            prev = t;
        }
        let n_cells = cells.len().max(1) as f64;
        Ok(Self {
            times,
            s0,
            s1,
            inv_tau,
            scale: inv_tau * inv_tau / (n_cells * params.f_ref_hz),
        })
    }

    /// `n(t)`.
    #[inline]
    pub fn n(&self, t: f64) -> f64 {
        let j = self.times.partition_point(|&tk| tk <= t);
        if j == 0 {
            return 0.0;
        }
        let j = j - 1;
        let d = t - self.times[j];
        self.scale * (-d * self.inv_tau).exp() * (self.s1[j] + d * self.s0[j])
    }

    /// The spikes of the group, sorted, s.
    pub fn times(&self) -> &[f64] {
        &self.times
    }
}

/// `n(t)` given as samples, linearly interpolated and held constant outside
/// the sampled range.
#[derive(Debug, Clone, PartialEq)]
pub struct SampledDrive {
    t: Vec<f64>,
    n: Vec<f64>,
}

impl SampledDrive {
    /// Validates the samples: at least one, times finite and strictly
    /// increasing, values finite and non-negative. Errors name `source_name`
    /// and the 1-based sample number.
    pub fn new(source_name: &str, t: Vec<f64>, n: Vec<f64>) -> Result<Self, ActivationError> {
        let bad = |line: usize, rule: String| ActivationError::BadRow {
            source_name: source_name.to_owned(),
            line,
            rule,
        };
        if t.is_empty() || t.len() != n.len() {
            return Err(bad(
                1,
                format!(
                    "need equally many times and values, at least one ({} and {})",
                    t.len(),
                    n.len()
                ),
            ));
        }
        for i in 0..t.len() {
            if !t[i].is_finite() {
                return Err(bad(i + 1, format!("time {} is not finite", t[i])));
            }
            if i > 0 && t[i] <= t[i - 1] {
                return Err(bad(i + 1, format!("time {} s does not increase", t[i])));
            }
            if !(n[i].is_finite() && n[i] >= 0.0) {
                return Err(bad(
                    i + 1,
                    format!("drive {} must be finite and >= 0", n[i]),
                ));
            }
        }
        Ok(Self { t, n })
    }

    /// `n(t)`.
    #[inline]
    pub fn n(&self, t: f64) -> f64 {
        let j = self.t.partition_point(|&tk| tk <= t);
        if j == 0 {
            return self.n[0];
        }
        if j == self.t.len() {
            return self.n[j - 1];
        }
        let w = (t - self.t[j - 1]) / (self.t[j] - self.t[j - 1]);
        self.n[j - 1] + w * (self.n[j] - self.n[j - 1])
    }
}

/// A neural drive `n(t)`.
#[derive(Debug, Clone, PartialEq)]
pub enum Drive {
    /// A constant drive (zero: a silent nerve).
    Constant(f64),
    /// From spike times.
    Spikes(SpikeDrive),
    /// From samples.
    Sampled(SampledDrive),
}

impl Drive {
    /// `n(t)`.
    #[inline]
    pub fn n(&self, t: f64) -> f64 {
        match self {
            Drive::Constant(n) => *n,
            Drive::Spikes(d) => d.n(t),
            Drive::Sampled(d) => d.n(t),
        }
    }
}
