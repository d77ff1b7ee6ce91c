//! The mill driven by a model of the gastric network (seed, section 5: "to
//! combine it with models of the gastric network and sensory receptors").
//!
//! State: the mill's 31 | the network's 33 (`stg_network`). Each motor
//! neuron type's mean firing rate over the reference frequency is the drive
//! `n(t)` of the muscles it innervates (the model's `[innervation]`). With the
//! loop closed, stretch receptors on chosen muscles feed the strain
//! `max(0, (L - L_rest) / L_rest)` times a gain into chosen cells.

use crate::ModelError;
use crate::model::{MUSCLES, MillModel, MillState, N_STATE, NEURONS};
use crate::simulate::{Cycles, RunOptions, RunOutcome, run_system};
use integrator::{OdeSystem, State};
use ossicle_kin::Lengths;
use std::ops::ControlFlow;
use stg_network::{N_CELLS, N_NET, NetState, Network, TYPES};

/// Dimension of the coupled state.
pub const N_LOOP: usize = N_STATE + N_NET;

/// The coupled system.
pub struct LoopSystem<'a> {
    model: &'a MillModel,
    net: &'a Network,
    closed: bool,
    /// (muscle index, cells, gain)
    receptors: Vec<(usize, Vec<usize>, f64)>,
    rest: Lengths,
    /// Index into the network's types of each of [`NEURONS`].
    type_of: [usize; 7],
    /// The [`NEURONS`] that drive a muscle (only their rates are needed).
    driving: Vec<usize>,
    f_ref: f64,
}

impl<'a> LoopSystem<'a> {
    /// Couples `model` and `net`; `closed` switches the sensory feedback on.
    /// Errors name a receptor on an unknown muscle.
    pub fn new(model: &'a MillModel, net: &'a Network, closed: bool) -> Result<Self, ModelError> {
        let mut receptors = Vec::new();
        for (k, (muscle, cells, gain)) in net.receptors().iter().enumerate() {
            let i = MUSCLES.iter().position(|m| m == muscle).ok_or_else(|| {
                crate::config::invalid(
                    "network",
                    &format!("receptor[{k}].muscle"),
                    muscle,
                    &format!("unknown muscle (expected {})", MUSCLES.join(", ")),
                )
            })?;
            receptors.push((i, cells.clone(), *gain));
        }
        let type_of = std::array::from_fn(|k| {
            TYPES
                .iter()
                .position(|(t, _)| *t == NEURONS[k])
                .unwrap_or(0)
        });
        let mut driving: Vec<usize> = model.innervation().iter().flatten().copied().collect();
        driving.sort_unstable();
        driving.dedup();
        Ok(Self {
            model,
            net,
            closed,
            receptors,
            rest: model.skeleton().lengths(model.skeleton().rest()),
            type_of,
            driving,
            f_ref: model.drive_params().f_ref_hz,
        })
    }

    /// The starting state: the mill at rest, the network at its initial state.
    pub fn initial_state(&self) -> Result<State<N_LOOP>, ModelError> {
        let mut y = State::<N_LOOP>::zeros();
        y.fixed_rows_mut::<N_STATE>(0)
            .copy_from(&self.model.rest_state()?);
        y.fixed_rows_mut::<N_NET>(N_STATE)
            .copy_from(&self.net.initial_state());
        Ok(y)
    }

    /// The mill state and the drives of the neuron types.
    #[inline]
    pub fn split(&self, y: &State<N_LOOP>) -> (MillState, [f64; 7], NetState) {
        let ym: MillState = y.fixed_rows::<N_STATE>(0).into_owned();
        let yn: NetState = y.fixed_rows::<N_NET>(N_STATE).into_owned();
        let mut n = [0.0; 7];
        for &k in &self.driving {
            n[k] = self.net.type_rate(&yn, self.type_of[k]) / self.f_ref;
        }
        (ym, n, yn)
    }
}

impl OdeSystem<N_LOOP> for LoopSystem<'_> {
    fn rhs(&self, _t: f64, y: &State<N_LOOP>) -> State<N_LOOP> {
        let (ym, n, yn) = self.split(y);
        let (dm, l) = self.model.derivative(&ym, &n);
        let mut input = [0.0; N_CELLS];
        if self.closed {
            for (i, cells, gain) in &self.receptors {
                let strain = ((l[*i] - self.rest[*i]) / self.rest[*i]).max(0.0);
                for &c in cells {
                    input[c] += gain * strain;
                }
            }
        }
        let dn = self.net.rhs(&yn, &input);
        let mut dy = State::<N_LOOP>::zeros();
        dy.fixed_rows_mut::<N_STATE>(0).copy_from(&dm);
        dy.fixed_rows_mut::<N_NET>(N_STATE).copy_from(&dn);
        dy
    }
}

/// Firing rates of the network's types, decimated like the mill's trace.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NetTrace {
    /// Time, s.
    pub t: Vec<f64>,
    /// Mean rate of each type in [`stg_network::TYPES`] order, Hz.
    pub rates: [Vec<f64>; 7],
    /// Membrane potential of each cell.
    pub v: [Vec<f64>; N_CELLS],
}

/// Runs the coupled model; the cycles of the analysis start at LG's burst
/// onsets (its drive rising through 5 Hz / f_ref).
pub fn run_loop(
    model: &MillModel,
    net: &Network,
    closed: bool,
    opts: &RunOptions,
    mut sink: impl FnMut(&crate::model::Observation) -> ControlFlow<()>,
    progress: impl FnMut(f64),
) -> Result<(RunOutcome, NetTrace), ModelError> {
    let sys = LoopSystem::new(model, net, closed)?;
    let y0 = sys.initial_state()?;
    let mut trace = NetTrace::default();
    let stride = ((opts.duration / model.solver().output_step) as usize)
        .div_ceil(crate::simulate::TRACE_POINTS)
        .max(1);
    let mut k = 0usize;
    let net_view = std::cell::RefCell::new(Vec::<(f64, NetState)>::new());
    let lg = NEURONS.iter().position(|n| *n == "LG").unwrap_or(0);
    let outcome = run_system(
        model,
        &sys,
        y0,
        |t, y| {
            let (ym, n, yn) = sys.split(y);
            net_view.borrow_mut().push((t, yn));
            (ym, n)
        },
        Cycles::Onsets {
            neuron: lg,
            level: 5.0 / model.drive_params().f_ref_hz,
        },
        opts,
        |o| {
            for (t, yn) in net_view.borrow_mut().drain(..) {
                if k % stride == 0 {
                    trace.t.push(t);
                    let r = net.type_rates(&yn);
                    for (v, x) in trace.rates.iter_mut().zip(r) {
                        v.push(x);
                    }
                    for (i, v) in trace.v.iter_mut().enumerate() {
                        v.push(yn[i]);
                    }
                }
                k += 1;
            }
            sink(o)
        },
        progress,
    )?;
    Ok((outcome, trace))
}
