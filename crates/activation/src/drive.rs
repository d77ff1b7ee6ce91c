//! The neural drive `n(t)`: the normalised firing frequency of eq. (4).

use crate::{ActivationError, SpikeTrain, positive};
use serde::{Deserialize, Serialize};

/// How spike times become a normalised firing frequency.
///
/// Each spike contributes a unit-area gamma kernel of order `k`,
/// `K(s) = s^(k-1) exp(-s / tau) / (tau^k (k-1)!)` for `s >= 0` (causal;
/// `k = 2` is the alpha kernel; order `k` is `k - 2` times continuously
/// differentiable at the spike, which lets adaptive integrators take long
/// steps across spikes), so that a regular train at `f` Hz has mean rate `f`.
/// The rate is averaged over the cells of the group and divided by the
/// reference frequency: `n(t) = sum_j K(t - t_j) / (cells * f_ref)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriveParams {
    /// Reference frequency at which `n = 1`, Hz.
    pub f_ref_hz: f64,
    /// Time constant `tau` of the rate kernel, s (the kernel peaks at `(k-1) tau`).
    pub kernel_tau: f64,
    /// Order `k` of the gamma kernel, 1 to [`MAX_KERNEL_ORDER`] (default 2, the alpha kernel).
    #[serde(default = "alpha_order")]
    pub kernel_order: usize,
}

fn alpha_order() -> usize {
    2
}

/// Largest kernel order.
pub const MAX_KERNEL_ORDER: usize = 8;

impl DriveParams {
    /// Checks both values are positive and finite and the order in range.
    pub fn validate(&self) -> Result<(), ActivationError> {
        positive("drive.f_ref_hz", self.f_ref_hz)?;
        positive("drive.kernel_tau", self.kernel_tau)?;
        if !(1..=MAX_KERNEL_ORDER).contains(&self.kernel_order) {
            return Err(ActivationError::InvalidParameter {
                name: "drive.kernel_order".into(),
                value: self.kernel_order as f64,
                rule: "must be an integer from 1 to 8",
            });
        }
        Ok(())
    }
}

/// `n(t)` from the spikes of one or more cells (see [`DriveParams`]).
///
/// Evaluation is O(log spikes) and allocation-free: with `D_i = t_j - t_i`
/// for the spikes up to the last one `t_j` before `t`, the moments
/// `M_q = sum_i D_i^q exp(-D_i / tau)`, `q < k`, are kept at every spike, and
/// `sum_i (t - t_i)^(k-1) exp(-(t - t_i)/tau) = exp(-d/tau) sum_q C(k-1, q) d^(k-1-q) M_q`
/// with `d = t - t_j`.
#[derive(Debug)]
pub struct SpikeDrive {
    /// All spikes of the group, sorted.
    times: Vec<f64>,
    /// The number of spikes at or before the time of the previous call: a
    /// cursor that makes the next look-up O(1) when time moves little, as it
    /// does between the stages of a step (relaxed atomics keep it `Sync`).
    cursor: std::sync::atomic::AtomicUsize,
    /// `order` moments per spike, row-major.
    moments: Vec<f64>,
    order: usize,
    /// Binomial coefficients `C(k-1, q)`.
    binom: [f64; MAX_KERNEL_ORDER],
    inv_tau: f64,
    /// `1 / (tau^k (k-1)! cells f_ref)`.
    scale: f64,
}

impl SpikeDrive {
    /// The drive of a group of cells (all cells of one neuron type, say).
    pub fn new(cells: &[&SpikeTrain], params: &DriveParams) -> Result<Self, ActivationError> {
        params.validate()?;
        let k = params.kernel_order;
        let mut times: Vec<f64> = cells
            .iter()
            .flat_map(|c| c.times().iter().copied())
            .collect();
        times.sort_by(f64::total_cmp);
        let inv_tau = 1.0 / params.kernel_tau;
        let binomial = |n: usize, r: usize| -> f64 {
            (0..r).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
        };
        let mut moments = Vec::with_capacity(times.len() * k);
        let mut prev_m = [0.0f64; MAX_KERNEL_ORDER];
        let mut prev_t = f64::NEG_INFINITY;
        for &t in &times {
            let delta = t - prev_t;
            let mut m = [0.0f64; MAX_KERNEL_ORDER];
            if delta.is_finite() {
                let decay = (-delta * inv_tau).exp();
                for (q, mq) in m.iter_mut().enumerate().take(k) {
                    // sum_r C(q, r) delta^(q-r) M_r(previous)
                    let mut acc = 0.0;
                    let mut dpow = 1.0;
                    for r in (0..=q).rev() {
                        acc += binomial(q, r) * dpow * prev_m[r];
                        dpow *= delta;
                    }
                    *mq = decay * acc;
                }
            }
            m[0] += 1.0;
            moments.extend_from_slice(&m[..k]);
            prev_m = m;
            prev_t = t;
        }
        let factorial: f64 = (1..k).map(|i| i as f64).product();
        let n_cells = cells.len().max(1) as f64;
        let mut binom = [0.0; MAX_KERNEL_ORDER];
        for (q, b) in binom.iter_mut().enumerate().take(k) {
            *b = binomial(k - 1, q);
        }
        Ok(Self {
            times,
            cursor: std::sync::atomic::AtomicUsize::new(0),
            moments,
            order: k,
            binom,
            inv_tau,
            scale: inv_tau.powi(k as i32) / (factorial * n_cells * params.f_ref_hz),
        })
    }

    /// The number of spikes at or before `t`: a short walk from `cursor`
    /// (the count at the time of the previous call, updated), a binary
    /// search if that is far.
    #[inline]
    fn count_from(&self, t: f64, cursor: &mut usize) -> usize {
        let times = &self.times;
        let mut j = (*cursor).min(times.len());
        let mut steps = 0;
        while j < times.len() && times[j] <= t && steps < 8 {
            j += 1;
            steps += 1;
        }
        while j > 0 && times[j - 1] > t && steps < 8 {
            j -= 1;
            steps += 1;
        }
        if steps == 8 {
            j = times.partition_point(|&tk| tk <= t);
        }
        *cursor = j;
        j
    }

    /// `n(t)`.
    #[inline]
    pub fn n(&self, t: f64) -> f64 {
        use std::sync::atomic::Ordering::Relaxed;
        let mut cursor = self.cursor.load(Relaxed);
        let n = self.n_from(t, &mut cursor);
        self.cursor.store(cursor, Relaxed);
        n
    }

    /// `n(t)` with a cursor of the caller's ([`SpikeDrive::n`] keeps one
    /// of its own): for callers that follow several times at once, as
    /// lanes at times of their own do. The value does not depend on it.
    #[inline]
    pub fn n_from(&self, t: f64, cursor: &mut usize) -> f64 {
        let j = self.count_from(t, cursor);
        if j == 0 {
            return 0.0;
        }
        let j = j - 1;
        let d = t - self.times[j];
        let k = self.order;
        let m = &self.moments[j * k..j * k + k];
        // sum_q C(k-1, q) d^(k-1-q) M_q, by Horner in d from q = 0 upward.
        let mut acc = 0.0;
        for (b, mq) in self.binom.iter().zip(m) {
            acc = acc * d + b * mq;
        }
        self.scale * (-d * self.inv_tau).exp() * acc
    }

    /// The spikes of the group, sorted, s.
    pub fn times(&self) -> &[f64] {
        &self.times
    }
}

impl Clone for SpikeDrive {
    fn clone(&self) -> Self {
        Self {
            times: self.times.clone(),
            cursor: std::sync::atomic::AtomicUsize::new(0),
            moments: self.moments.clone(),
            order: self.order,
            binom: self.binom,
            inv_tau: self.inv_tau,
            scale: self.scale,
        }
    }
}

impl PartialEq for SpikeDrive {
    /// Equal drives give equal `n(t)`; the cursor is not part of the value.
    fn eq(&self, other: &Self) -> bool {
        self.times == other.times
            && self.moments == other.moments
            && self.order == other.order
            && self.inv_tau == other.inv_tau
            && self.scale == other.scale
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

    /// `n(t)` with a cursor of the caller's ([`SpikeDrive::n_from`]).
    #[inline]
    pub fn n_from(&self, t: f64, cursor: &mut usize) -> f64 {
        match self {
            Drive::Spikes(d) => d.n_from(t, cursor),
            _ => self.n(t),
        }
    }
}
