//! The gastric circuit of the stomatogastric ganglion (seed, Figure 1b): 11
//! neurons of 7 types, GM x4, LPG x2, DG, AM, LG, MG and Int1, as
//! Rowat-Selverston two-variable cells (Rowat & Selverston 1993):
//!
//! `tau_m dV/dt = -(V - A_f tanh(sigma_f V / A_f) + q - I_ext - I_syn)`,
//! `tau_s dq/dt = -q + sigma_s (V - E_s)`,
//!
//! with graded chemical synapses `g s(V_pre) (E - V_post)`, `s` a sigmoid of
//! the presynaptic potential, optionally through a first-order filter of time
//! constant `tau` (a delayed, slow synapse), and electrical coupling
//! `g (V_pre - V_post)`. Each cell's output is a firing rate, a sigmoid of its
//! potential. Voltages are dimensionless (the model's), time in s, rates in Hz.
//!
//! State: `V` (11) | `q` (11) | slow synaptic input per cell (11).

use nalgebra::SVector;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Number of cells.
pub const N_CELLS: usize = 11;
/// Dimension of the network state.
pub const N_NET: usize = 3 * N_CELLS;
/// The network state.
pub type NetState = SVector<f64, N_NET>;
/// The cells, in state order.
pub const CELLS: [&str; N_CELLS] = [
    "GM1", "GM2", "GM3", "GM4", "LPG1", "LPG2", "DG", "AM", "LG", "MG", "Int1",
];
/// Number of cell types.
pub const N_TYPES: usize = 7;
/// The cell types, with the cells of each.
pub const TYPES: [(&str, &[usize]); N_TYPES] = [
    ("GM", &[0, 1, 2, 3]),
    ("LPG", &[4, 5]),
    ("DG", &[6]),
    ("AM", &[7]),
    ("LG", &[8]),
    ("MG", &[9]),
    ("Int1", &[10]),
];

/// The errors of the network crate.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NetError {
    /// A value or name breaks a rule.
    #[error("network: `{key}`: {rule}")]
    Invalid {
        /// Dotted key.
        key: String,
        /// The rule.
        rule: String,
    },
}

fn bad(key: impl Into<String>, rule: impl Into<String>) -> NetError {
    NetError::Invalid {
        key: key.into(),
        rule: rule.into(),
    }
}

/// Parameters of one cell type.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CellParams {
    /// Membrane time constant, s.
    pub tau_m: f64,
    /// Slow (adaptation) time constant, s.
    pub tau_s: f64,
    /// Amplitude of the fast current.
    pub a_f: f64,
    /// Gain of the fast current (> 1: bistable membrane).
    pub sigma_f: f64,
    /// Gain of the slow current.
    pub sigma_s: f64,
    /// Reversal of the slow current.
    pub e_s: f64,
    /// Tonic drive (modulators act here).
    pub i_ext: f64,
}

/// A synapse between cell types (every cell of `from` to every cell of `to`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SynapseConfig {
    /// Presynaptic type.
    pub from: String,
    /// Postsynaptic type.
    pub to: String,
    /// `chemical` or `electrical`.
    pub kind: SynapseKind,
    /// Conductance.
    pub g: f64,
    /// Reversal potential (chemical).
    #[serde(default)]
    pub e_rev: f64,
    /// Filter time constant, s (chemical; 0 = instantaneous, > 0 = delayed, slow).
    #[serde(default)]
    pub tau: f64,
    /// Free text: source.
    #[serde(default)]
    pub note: String,
}

/// Synapse kinds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SynapseKind {
    /// Graded chemical synapse.
    Chemical,
    /// Electrical coupling.
    Electrical,
}

/// Presynaptic activation and firing-rate sigmoids.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sigmoids {
    /// Synaptic threshold.
    pub syn_threshold: f64,
    /// Synaptic slope.
    pub syn_slope: f64,
    /// Firing threshold.
    pub rate_threshold: f64,
    /// Firing slope.
    pub rate_slope: f64,
    /// Largest firing rate, Hz.
    pub rate_max_hz: f64,
}

/// Sensory feedback: a stretch receptor on a muscle, exciting cells.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReceptorConfig {
    /// Muscle whose stretch it senses (e.g. `gm1`).
    pub muscle: String,
    /// Cell type it drives.
    pub to: String,
    /// Input per unit strain `(L - L_rest) / L_rest` (only lengthening counts).
    pub gain: f64,
    /// Free text: source.
    #[serde(default)]
    pub note: String,
}

/// A network file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NetworkConfig {
    /// Cell parameters by type (every type needs one).
    pub cells: BTreeMap<String, CellParams>,
    /// Synapses.
    #[serde(rename = "synapse")]
    pub synapses: Vec<SynapseConfig>,
    /// Sigmoids.
    pub sigmoids: Sigmoids,
    /// Sensory receptors (used in closed loop).
    #[serde(default, rename = "receptor")]
    pub receptors: Vec<ReceptorConfig>,
    /// Modulator presets: type -> change of `i_ext`.
    #[serde(default)]
    pub modulators: BTreeMap<String, BTreeMap<String, f64>>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Syn {
    from: usize,
    to: usize,
    g: f64,
    e: f64,
    slow: bool,
    electrical: bool,
}

/// A validated network.
#[derive(Debug, Clone, PartialEq)]
pub struct Network {
    cell: [CellParams; N_CELLS],
    syns: Vec<Syn>,
    /// Filter time constant of each cell's slow input (the largest `tau` of its slow synapses).
    slow_tau: [f64; N_CELLS],
    sig: Sigmoids,
    /// (muscle name, cell indices, gain)
    receptors: Vec<(String, Vec<usize>, f64)>,
}

/// `tanh` through one exponential (`1 - 2 / (1 + e^(2x))`), about twice as
/// fast as libm's on the hot path; exact to rounding for |x| < 350.
#[inline]
fn tanh(x: f64) -> f64 {
    let x = x.clamp(-350.0, 350.0);
    1.0 - 2.0 / (1.0 + (2.0 * x).exp())
}

fn type_cells(name: &str) -> Option<&'static [usize]> {
    TYPES.iter().find(|(t, _)| *t == name).map(|(_, c)| *c)
}

fn finite(key: &str, v: f64) -> Result<(), NetError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(bad(key, format!("{v} is not finite")))
    }
}

impl Network {
    /// Validates a config, with the modulator preset `modulator` applied
    /// (`None`: the isolated, unmodulated ganglion).
    pub fn new(cfg: &NetworkConfig, modulator: Option<&str>) -> Result<Self, NetError> {
        for name in cfg.cells.keys() {
            if type_cells(name).is_none() {
                return Err(bad(
                    format!("cells.{name}"),
                    format!(
                        "unknown neuron type (expected {})",
                        TYPES.map(|(t, _)| t).join(", ")
                    ),
                ));
            }
        }
        let mut cell = [cfg
            .cells
            .values()
            .next()
            .copied()
            .ok_or_else(|| bad("cells", "empty"))?; N_CELLS];
        for (t, idx) in TYPES {
            let p = cfg
                .cells
                .get(t)
                .ok_or_else(|| bad(format!("cells.{t}"), "missing"))?;
            for (k, v) in [("tau_m", p.tau_m), ("tau_s", p.tau_s), ("a_f", p.a_f)] {
                if !(v.is_finite() && v > 0.0) {
                    return Err(bad(
                        format!("cells.{t}.{k}"),
                        format!("{v} must be finite and > 0"),
                    ));
                }
            }
            for (k, v) in [
                ("sigma_f", p.sigma_f),
                ("sigma_s", p.sigma_s),
                ("e_s", p.e_s),
                ("i_ext", p.i_ext),
            ] {
                finite(&format!("cells.{t}.{k}"), v)?;
            }
            for &i in idx {
                cell[i] = *p;
            }
        }
        if let Some(m) = modulator {
            let preset = cfg
                .modulators
                .get(m)
                .ok_or_else(|| bad(format!("modulators.{m}"), "no such modulator preset"))?;
            for (t, d) in preset {
                let idx = type_cells(t)
                    .ok_or_else(|| bad(format!("modulators.{m}.{t}"), "unknown neuron type"))?;
                finite(&format!("modulators.{m}.{t}"), *d)?;
                for &i in idx {
                    cell[i].i_ext += d;
                }
            }
        }
        let mut syns = Vec::new();
        let mut slow_tau = [0.0; N_CELLS];
        for (k, s) in cfg.synapses.iter().enumerate() {
            let key = |f: &str| format!("synapse[{k}].{f}");
            let from = type_cells(&s.from)
                .ok_or_else(|| bad(key("from"), format!("`{}` is no neuron type", s.from)))?;
            let to = type_cells(&s.to).ok_or_else(|| {
                bad(
                    key("to"),
                    format!("`{}` is no neuron type: a synapse to nowhere", s.to),
                )
            })?;
            for (f, v) in [("g", s.g), ("e_rev", s.e_rev), ("tau", s.tau)] {
                finite(&key(f), v)?;
            }
            if s.g < 0.0 || s.tau < 0.0 {
                return Err(bad(key("g"), "conductance and tau must be >= 0"));
            }
            for &i in from {
                for &j in to {
                    if i == j {
                        continue;
                    }
                    let slow = s.kind == SynapseKind::Chemical && s.tau > 0.0;
                    if slow {
                        slow_tau[j] = f64::max(slow_tau[j], s.tau);
                    }
                    syns.push(Syn {
                        from: i,
                        to: j,
                        g: s.g,
                        e: s.e_rev,
                        slow,
                        electrical: s.kind == SynapseKind::Electrical,
                    });
                }
            }
        }
        let sg = &cfg.sigmoids;
        for (k, v) in [
            ("syn_slope", sg.syn_slope),
            ("rate_slope", sg.rate_slope),
            ("rate_max_hz", sg.rate_max_hz),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(
                    format!("sigmoids.{k}"),
                    format!("{v} must be finite and > 0"),
                ));
            }
        }
        finite("sigmoids.syn_threshold", sg.syn_threshold)?;
        finite("sigmoids.rate_threshold", sg.rate_threshold)?;
        let mut receptors = Vec::new();
        for (k, r) in cfg.receptors.iter().enumerate() {
            let idx = type_cells(&r.to).ok_or_else(|| {
                bad(
                    format!("receptor[{k}].to"),
                    format!("`{}` is no neuron type", r.to),
                )
            })?;
            finite(&format!("receptor[{k}].gain"), r.gain)?;
            receptors.push((r.muscle.clone(), idx.to_vec(), r.gain));
        }
        Ok(Self {
            cell,
            syns,
            slow_tau,
            sig: *sg,
            receptors,
        })
    }

    /// The receptors: (muscle name, driven cells, gain).
    pub fn receptors(&self) -> &[(String, Vec<usize>, f64)] {
        &self.receptors
    }

    /// A resting start, with the cells slightly desynchronised so that the
    /// half-centres can break symmetry.
    pub fn initial_state(&self) -> NetState {
        let mut y = NetState::zeros();
        for i in 0..N_CELLS {
            y[i] = -0.5 + 0.05 * i as f64;
        }
        // Int1 starts up, LG and MG down.
        y[10] = 1.0;
        y
    }

    #[inline]
    fn s(&self, v: f64) -> f64 {
        1.0 / (1.0 + (-(v - self.sig.syn_threshold) / self.sig.syn_slope).exp())
    }

    /// Firing rate of a cell at potential `v`, Hz.
    #[inline]
    pub fn rate(&self, v: f64) -> f64 {
        self.sig.rate_max_hz / (1.0 + (-(v - self.sig.rate_threshold) / self.sig.rate_slope).exp())
    }

    /// `dy/dt` with extra input current `input[i]` per cell (sensory feedback).
    pub fn rhs(&self, y: &NetState, input: &[f64; N_CELLS]) -> NetState {
        let mut dy = NetState::zeros();
        let mut s_pre = [0.0; N_CELLS];
        for (i, sp) in s_pre.iter_mut().enumerate() {
            *sp = self.s(y[i]);
        }
        let mut fast = [0.0; N_CELLS];
        let mut slow_target = [0.0; N_CELLS];
        for syn in &self.syns {
            let v_post = y[syn.to];
            if syn.electrical {
                fast[syn.to] += syn.g * (y[syn.from] - v_post);
            } else if syn.slow {
                slow_target[syn.to] += syn.g * s_pre[syn.from] * (syn.e - v_post);
            } else {
                fast[syn.to] += syn.g * s_pre[syn.from] * (syn.e - v_post);
            }
        }
        for i in 0..N_CELLS {
            let c = &self.cell[i];
            let v = y[i];
            let q = y[N_CELLS + i];
            let slow = y[2 * N_CELLS + i];
            let f = v - c.a_f * tanh(c.sigma_f * v / c.a_f);
            let i_syn = fast[i] + slow + input[i];
            dy[i] = -(f + q - c.i_ext - i_syn) / c.tau_m;
            dy[N_CELLS + i] = (-q + c.sigma_s * (v - c.e_s)) / c.tau_s;
            dy[2 * N_CELLS + i] = if self.slow_tau[i] > 0.0 {
                (slow_target[i] - slow) / self.slow_tau[i]
            } else {
                0.0
            };
        }
        dy
    }

    /// Mean firing rate of the cells of type `k` (index into [`TYPES`]), Hz.
    #[inline]
    pub fn type_rate(&self, y: &NetState, k: usize) -> f64 {
        let idx = TYPES[k].1;
        idx.iter().map(|&i| self.rate(y[i])).sum::<f64>() / idx.len() as f64
    }

    /// Mean firing rate of each cell type (in [`TYPES`] order), Hz.
    pub fn type_rates(&self, y: &NetState) -> [f64; N_TYPES] {
        std::array::from_fn(|k| self.type_rate(y, k))
    }
}
