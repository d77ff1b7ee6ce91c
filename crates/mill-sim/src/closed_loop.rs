//! The mill driven by a model of the gastric network (seed, section 5: "to
//! combine it with models of the gastric network and sensory receptors").
//!
//! State: the mill's [`N_STATE`] | the network's [`N_NET`] (`stg_network`). Each motor
//! neuron type's mean firing rate over the reference frequency is the drive
//! `n(t)` of the muscles it innervates (the model's `[innervation]`). With the
//! loop closed, stretch receptors on chosen muscles feed the strain
//! `max(0, (L - L_rest) / L_rest)` times a gain into chosen cells.

use crate::SimError;
use crate::simulate::{Cycles, Recorder, RunOptions, RunOutcome, output_grid, theta_of};
use integrator::{Linearization, Linearize, OdeSystem, State};
use mill_model::model::{MILL_LINEARIZATION, N_STIFF};
use mill_model::model::{MillModel, MillState, N_NEURONS, N_STATE, NEURONS, Neuron, NeuronRates};
use mill_model::run_config::RunConfig;
use nalgebra::SMatrix;
use ossicle_kin::{DOF, Lengths};
use std::ops::ControlFlow;
use stg_network::{N_CELLS, N_NET, NetState, Network, TYPES};

/// A network from its config file, with a modulator preset (`None`:
/// unmodulated); errors name the file.
pub fn load_network(
    src: &mill_model::model::Source,
    modulator: Option<&str>,
) -> Result<Network, SimError> {
    let cfg: stg_network::NetworkConfig = mill_model::config::parse_toml(&src.name, &src.text)?;
    Network::new(&cfg, modulator).map_err(|source| SimError::Network {
        file: src.name.clone(),
        source,
    })
}

/// The shipped network (`configs/network/gastric.toml`), validated, with a
/// modulator preset (`None`: unmodulated).
pub fn shipped_network(modulator: Option<&str>) -> Result<Network, SimError> {
    load_network(&mill_model::geometry::shipped_network_file(), modulator)
}

/// LG, whose burst onsets delimit the cycles (seed, section 3.3).
const LG: Neuron = match Neuron::from_const_name("LG") {
    Some(n) => n,
    None => panic!("LG is one of NEURONS"),
};

/// Where each of the mill's [`NEURONS`] is in the network's
/// [`stg_network::TYPES`] (the network lists them in its own order): every
/// type must be there, by name.
fn network_types() -> Result<[usize; N_NEURONS], SimError> {
    let mut out = [0; N_NEURONS];
    for (k, name) in NEURONS.iter().enumerate() {
        out[k] = TYPES.iter().position(|(t, _)| t == name).ok_or_else(|| {
            mill_model::config::invalid(
                "network",
                "types",
                name,
                "the network model has no cells of this neuron type, which the mill's innervation names",
            )
        })?;
    }
    Ok(out)
}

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
    type_of: [usize; N_NEURONS],
    /// The [`NEURONS`] that drive a muscle (only their rates are needed).
    driving: Vec<Neuron>,
    f_ref: f64,
}

impl<'a> LoopSystem<'a> {
    /// Couples `model` and `net`; `closed` switches the sensory feedback on.
    /// Errors name a receptor on an unknown muscle.
    pub fn new(model: &'a MillModel, net: &'a Network, closed: bool) -> Result<Self, SimError> {
        let mut receptors = Vec::new();
        for (k, (muscle, cells, gain)) in net.receptors().iter().enumerate() {
            let i = mill_model::model::MUSCLE_NAMES.index_of(
                "network",
                &format!("receptor[{k}].muscle"),
                muscle,
            )?;
            receptors.push((i, cells.clone(), *gain));
        }
        let type_of = network_types()?;
        let mut driving: Vec<Neuron> = model.innervation().iter().flatten().copied().collect();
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
    pub fn initial_state(&self) -> Result<State<N_LOOP>, SimError> {
        let mut y = State::<N_LOOP>::zeros();
        y.fixed_rows_mut::<N_STATE>(0)
            .copy_from(&self.model.rest_state()?);
        y.fixed_rows_mut::<N_NET>(N_STATE)
            .copy_from(&self.net.initial_state());
        Ok(y)
    }

    /// The mill state, the drives of the neuron types and the network state.
    #[inline]
    pub fn split(&self, y: &State<N_LOOP>) -> (MillState, NeuronRates, NetState) {
        let ym: MillState = y.fixed_rows::<N_STATE>(0).into_owned();
        let yn: NetState = y.fixed_rows::<N_NET>(N_STATE).into_owned();
        (ym, self.drives_of(&yn), yn)
    }

    /// The drive of each of [`NEURONS`] from the network state: rate / f_ref
    /// for the types that innervate a muscle, zero for the others.
    #[inline]
    pub fn drives_of(&self, yn: &NetState) -> NeuronRates {
        let mut n = [0.0; N_NEURONS];
        for &k in &self.driving {
            n[k.index()] = self.net.type_rate(yn, self.type_of[k.index()]) / self.f_ref;
        }
        n
    }

    /// The sensory input to each cell at path lengths `l` (zero in open loop).
    #[inline]
    pub fn receptor_input(&self, l: &Lengths) -> [f64; N_CELLS] {
        let mut input = [0.0; N_CELLS];
        if self.closed {
            for (i, cells, gain) in &self.receptors {
                let strain = ((l[*i] - self.rest[*i]) / self.rest[*i]).max(0.0);
                for &c in cells {
                    input[c] += gain * strain;
                }
            }
        }
        input
    }

    /// The cycles of the analysis: LG's burst onsets (its drive rising
    /// through 5 Hz / f_ref).
    fn cycles(&self) -> Cycles {
        Cycles::Onsets {
            neuron: LG,
            level: 5.0 / self.f_ref,
        }
    }
}

impl OdeSystem<N_LOOP> for LoopSystem<'_> {
    fn rhs_into(&self, _t: f64, y: &State<N_LOOP>, dy: &mut State<N_LOOP>) {
        let (ym, n, yn) = self.split(y);
        let (dm, l) = self.model.derivative(&ym, &n);
        let dn = self.net.rhs(&yn, &self.receptor_input(&l));
        dy.fixed_rows_mut::<N_STATE>(0).copy_from(&dm);
        dy.fixed_rows_mut::<N_NET>(N_STATE).copy_from(&dn);
    }
}

impl Linearize<N_LOOP> for LoopSystem<'_> {
    /// The mill's own analytic linearisation (its stiff block: Theta, the CE
    /// lengths and the activations, [`MillModel::linearization`]) at the
    /// mill's part of the state; the network (fastest time constant 50 ms)
    /// and the mill's electrical activities are integrated explicitly, as in
    /// a mill-only run. No right-hand side is evaluated for it, where forward
    /// differences in all 78 components took 78 and a dense 78 x 78 LU.
    fn linearize(
        &self,
        _t: f64,
        y: &State<N_LOOP>,
        _f: &State<N_LOOP>,
        jac: &mut SMatrix<f64, N_LOOP, N_LOOP>,
    ) -> Linearization {
        let ym: MillState = y.fixed_rows::<N_STATE>(0).into_owned();
        let mut jm = SMatrix::<f64, N_STATE, N_STATE>::zeros();
        self.model.linearization(&ym, &mut jm);
        jac.fixed_view_mut::<N_STIFF, N_STIFF>(0, 0)
            .copy_from(&jm.fixed_view::<N_STIFF, N_STIFF>(0, 0));
        MILL_LINEARIZATION
    }
}

/// Firing rates of the network's types, decimated like the mill's trace.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NetTrace {
    /// Time, s.
    pub t: Vec<f64>,
    /// Mean rate of each type in [`stg_network::TYPES`] order, Hz.
    pub rates: [Vec<f64>; stg_network::N_TYPES],
    /// Membrane potential of each cell.
    pub v: [Vec<f64>; N_CELLS],
}

impl NetTrace {
    /// The trace's columns by name: `t`, the rate of each type (`rate_LG`,
    /// Hz), the potential of each cell (`v_LG`, the cell model's units).
    pub fn columns(&self) -> Vec<(String, &[f64])> {
        let mut cols = vec![("t".to_owned(), self.t.as_slice())];
        cols.extend(
            TYPES
                .iter()
                .zip(&self.rates)
                .map(|((t, _), v)| (format!("rate_{t}"), v.as_slice())),
        );
        cols.extend(
            stg_network::CELLS
                .iter()
                .zip(&self.v)
                .map(|(c, v)| (format!("v_{c}"), v.as_slice())),
        );
        cols
    }

    /// The trace as CSV, [`NetTrace::columns`] in order; one row per
    /// figure-trace point (every k-th output row, at most
    /// [`crate::simulate::TRACE_POINTS`]).
    pub fn to_csv(&self) -> String {
        use std::fmt::Write;
        let cols = self.columns();
        let names: Vec<&str> = cols.iter().map(|(n, _)| n.as_str()).collect();
        let mut out = names.join(",");
        out.push('\n');
        for k in 0..self.t.len() {
            for (j, (_, v)) in cols.iter().enumerate() {
                let sep = if j == 0 { "" } else { "," };
                let _ = write!(out, "{sep}{:?}", v[k]);
            }
            out.push('\n');
        }
        out
    }

    fn push(&mut self, net: &Network, t: f64, yn: &NetState) {
        self.t.push(t);
        for (v, x) in self.rates.iter_mut().zip(net.type_rates(yn)) {
            v.push(x);
        }
        for (i, v) in self.v.iter_mut().enumerate() {
            v.push(yn[i]);
        }
    }
}

/// Runs the coupled model as one system by the model's method; the cycles
/// of the analysis start at LG's burst onsets.
pub fn run_loop(
    model: &MillModel,
    cfg: &RunConfig,
    net: &Network,
    closed: bool,
    opts: &RunOptions,
    mut sink: impl FnMut(&mill_model::model::Observation) -> ControlFlow<()>,
    mut progress: impl FnMut(f64),
) -> Result<(RunOutcome, NetTrace), SimError> {
    run_loop_dyn(model, cfg, net, closed, opts, &mut sink, &mut progress)
}

/// [`run_loop`]'s body, not generic: compiled once, here (as
/// [`crate::simulate::run_stimulated`]'s).
fn run_loop_dyn(
    model: &MillModel,
    cfg: &RunConfig,
    net: &Network,
    closed: bool,
    opts: &RunOptions,
    mut sink: &mut dyn FnMut(&mill_model::model::Observation) -> ControlFlow<()>,
    mut progress: &mut dyn FnMut(f64),
) -> Result<(RunOutcome, NetTrace), SimError> {
    use integrator::Method;
    let sys = LoopSystem::new(model, net, closed)?;
    let rec = std::cell::RefCell::new(Recorder::new(model, cfg, sys.cycles(), opts)?);
    let grid = output_grid(cfg, opts)?;
    let mut trace = NetTrace::default();
    let mut k = 0usize;
    let mut stats = integrator::Stats::default();
    let mut on_step = |t0: f64,
                       t1: f64,
                       y1: &State<N_LOOP>,
                       within: &dyn Fn(f64) -> State<N_LOOP>| {
        let n1 = sys.split(y1).1;
        rec.borrow_mut()
            .sample_step(t0, t1, &theta_of(y1), &|s| theta_of(&within(s)), Some(&n1));
    };
    let run =
        integrator::Run::new(&sys, &grid, sys.initial_state()?).with_step_observer(&mut on_step);
    let result = cfg.method()?.integrate_run(
        run,
        |t, y| {
            let (ym, n, yn) = sys.split(y);
            let mut rec = rec.borrow_mut();
            if rec.traces(k) {
                trace.push(net, t, &yn);
            }
            k += 1;
            rec.observe(t, &ym, &n, &mut sink, &mut progress)
        },
        &mut stats,
    );
    Ok((
        rec.into_inner().finish(result, stats, &mut progress)?,
        trace,
    ))
}

/// The coupled model integrated multirate: the network, whose fastest time
/// constant is 50 ms, by one RK4 step per output interval `H` (the model's
/// `output_step`), the mill by its own method inside each interval with the
/// network's drives interpolated linearly across it and the receptor input
/// held at the interval's start. A first-order coupling in the feedback
/// (zero-order hold over H), exact in open loop up to the network's own
/// step; docs/network.md gives the difference to [`run_loop`].
pub fn run_loop_multirate(
    model: &MillModel,
    cfg: &RunConfig,
    net: &Network,
    closed: bool,
    opts: &RunOptions,
    mut sink: impl FnMut(&mill_model::model::Observation) -> ControlFlow<()>,
    mut progress: impl FnMut(f64),
) -> Result<(RunOutcome, NetTrace), SimError> {
    run_loop_multirate_dyn(model, cfg, net, closed, opts, &mut sink, &mut progress)
}

/// [`run_loop_multirate`]'s body, not generic: compiled once, here (as
/// [`crate::simulate::run_stimulated`]'s).
fn run_loop_multirate_dyn(
    model: &MillModel,
    cfg: &RunConfig,
    net: &Network,
    closed: bool,
    opts: &RunOptions,
    mut sink: &mut dyn FnMut(&mill_model::model::Observation) -> ControlFlow<()>,
    mut progress: &mut dyn FnMut(f64),
) -> Result<(RunOutcome, NetTrace), SimError> {
    use activation::{Drive, SampledDrive};
    use integrator::{IntegratorError, Method, OutputGrid, Rk4, Stats};
    let sys = LoopSystem::new(model, net, closed)?;
    let mut rec = Recorder::new(model, cfg, sys.cycles(), opts)?;
    let grid = output_grid(cfg, opts)?;
    let method = cfg.method()?;
    let y0 = sys.initial_state()?;
    let mut ym: MillState = y0.fixed_rows::<N_STATE>(0).into_owned();
    let mut yn: NetState = y0.fixed_rows::<N_NET>(N_STATE).into_owned();
    let mut trace = NetTrace::default();
    let mut stats = Stats::default();
    let mut n0 = sys.drives_of(&yn);
    if rec.traces(0) {
        trace.push(net, 0.0, &yn);
    }
    let mut result: Result<(), IntegratorError> = Ok(());
    if rec
        .observe(0.0, &ym, &n0, &mut sink, &mut progress)
        .is_continue()
    {
        for k in 1..grid.len() {
            let (t0, t1) = (grid.time(k - 1), grid.time(k));
            // Network: one RK4 step with the receptor input held at t0.
            let input = if closed {
                sys.receptor_input(
                    &model
                        .skeleton()
                        .lengths(&ym.fixed_rows::<DOF>(0).into_owned()),
                )
            } else {
                [0.0; N_CELLS]
            };
            let f = |_t: f64, y: &NetState| net.rhs(y, &input);
            yn = Rk4::step(&f, t0, &yn, t1 - t0);
            let n1 = sys.drives_of(&yn);
            // Mill: its own method across [t0, t1], drives linear in between.
            let drives: mill_model::model::Drives = std::array::from_fn(|j| {
                SampledDrive::new(
                    "network",
                    vec![t0, t1],
                    vec![n0[j].max(0.0), n1[j].max(0.0)],
                )
                .map_or(Drive::Constant(n1[j]), Drive::Sampled)
            });
            let mill = model.system(&drives);
            let sub = OutputGrid::new(t0, t1, t1 - t0).map_err(|source| SimError::Grid {
                context: "interval".into(),
                source,
            })?;
            let mut end = ym;
            stats.rhs_evals += 4; // the network's RK4 step
            // The drives are linear across the interval: at a step's ends, exactly.
            let (ta, tb) = (t0, t1);
            let at = |t: f64| -> NeuronRates {
                let w = (t - ta) / (tb - ta);
                std::array::from_fn(|j| n0[j] + w * (n1[j] - n0[j]))
            };
            let mut on_step =
                |t0: f64, t1: f64, y1: &MillState, within: &dyn Fn(f64) -> MillState| {
                    rec.sample_step(
                        t0,
                        t1,
                        &theta_of(y1),
                        &|s| theta_of(&within(s)),
                        Some(&at(t1)),
                    );
                };
            let run = integrator::Run::new(&mill, &sub, ym).with_step_observer(&mut on_step);
            if let Err(e) = method.integrate_run(
                run,
                |_, y| {
                    end = *y;
                    ControlFlow::Continue(())
                },
                &mut stats,
            ) {
                result = Err(e);
                break;
            }
            ym = end;
            n0 = n1;
            if rec.traces(k as usize) {
                trace.push(net, t1, &yn);
            }
            if rec
                .observe(t1, &ym, &n1, &mut sink, &mut progress)
                .is_break()
            {
                result = Err(IntegratorError::Stopped { t: t1 });
                break;
            }
        }
    }
    let outcome = rec.finish(result, stats, &mut progress)?;
    Ok((outcome, trace))
}
