//! The joint fit of all traces as a least-squares problem ([`Gm1Fit`], an
//! [`lsq::Problem`]) in log-parameters, with a linear baseline per trace.

use super::*;

/// The joint fit of all traces, as an [`lsq::Problem`] in log-parameters.
pub struct Gm1Fit<'a> {
    pub(super) traces: &'a [Trace],
    pub(super) base: ParamSet,
    pub(super) free: Vec<Param>,
    pub(super) dt: f64,
    /// Asked before every evaluation of the residuals: true stops the fit.
    pub(super) stop: Option<&'a (dyn Fn() -> bool + Sync)>,
    /// Whether `stop` has said so.
    pub(super) stopped: std::sync::atomic::AtomicBool,
}

impl<'a> Gm1Fit<'a> {
    /// `free` parameters are fitted; the others stay at their values in `base`.
    pub fn new(traces: &'a [Trace], base: ParamSet, free: Vec<Param>, dt: f64) -> Self {
        Self {
            traces,
            base,
            free,
            dt,
            stop: None,
            stopped: std::sync::atomic::AtomicBool::new(false),
        }
    }

    /// This fit, stopped at its next evaluation of the residuals once
    /// `stop()` is true (a finer grain than an iteration: one evaluation
    /// simulates every trace once).
    pub fn with_stop(self, stop: &'a (dyn Fn() -> bool + Sync)) -> Self {
        Self {
            stop: Some(stop),
            ..self
        }
    }

    /// The free parameters.
    pub fn free(&self) -> &[Param] {
        &self.free
    }

    /// The parameter set at log-parameters `p`.
    pub fn params_at(&self, p: &[f64]) -> ParamSet {
        let mut s = self.base;
        for (par, v) in self.free.iter().zip(p) {
            par.set(&mut s, v.exp());
        }
        s
    }

    /// Log-parameters of a set.
    pub fn log_params(&self, s: &ParamSet) -> Vec<f64> {
        self.free.iter().map(|p| p.get(s).ln()).collect()
    }

    /// The model's tension for one trace at the sample times.
    pub fn model_trace(&self, s: &ParamSet, tr: &Trace) -> Result<Vec<f64>, FitError> {
        let duration = (tr.tension.len() - 1) as f64 * tr.step;
        let cfg = IsometricConfig {
            muscle_length: tr.muscle_length,
            duration,
            output_step: tr.step,
            dt: self.dt,
            stimulus: tr.stimulus,
            drive: s.drive,
            activation: s.activation,
            muscle: s.muscle,
        };
        let exp = Isometric::new(&tr.file, &cfg)?;
        let mut out = Vec::with_capacity(tr.tension.len());
        exp.run(|row| out.push(row.tension))?;
        out.truncate(tr.tension.len());
        Ok(out)
    }

    /// Residuals of one trace after removing the best linear baseline.
    pub(super) fn trace_residuals(
        &self,
        s: &ParamSet,
        tr: &Trace,
    ) -> Result<(Vec<f64>, [f64; 2]), FitError> {
        let m = self.model_trace(s, tr)?;
        let d: Vec<f64> = tr.tension.iter().zip(&m).map(|(y, m)| y - m).collect();
        let b = baseline(&d, tr.step);
        let r = d
            .iter()
            .enumerate()
            .map(|(k, v)| v - b[0] - b[1] * k as f64 * tr.step)
            .collect();
        Ok((r, b))
    }

    /// Per-trace baselines (offset mN, slope mN/s) at log-parameters `p`.
    pub fn baselines(&self, p: &[f64]) -> Result<Vec<[f64; 2]>, FitError> {
        let s = self.params_at(p);
        self.traces
            .iter()
            .map(|tr| Ok(self.trace_residuals(&s, tr)?.1))
            .collect()
    }

    /// Residual RMS per trace, mN.
    pub fn rms_per_trace(&self, p: &[f64]) -> Result<Vec<f64>, FitError> {
        let s = self.params_at(p);
        self.traces
            .iter()
            .map(|tr| {
                let (r, _) = self.trace_residuals(&s, tr)?;
                Ok((r.iter().map(|v| v * v).sum::<f64>() / r.len() as f64).sqrt())
            })
            .collect()
    }
}

/// Least-squares offset and slope of `d` sampled every `step`.
pub(super) fn baseline(d: &[f64], step: f64) -> [f64; 2] {
    let n = d.len() as f64;
    let tm = (n - 1.0) * step / 2.0;
    let mut sxx = 0.0;
    let mut sxy = 0.0;
    let mean = d.iter().sum::<f64>() / n;
    for (k, v) in d.iter().enumerate() {
        let x = k as f64 * step - tm;
        sxx += x * x;
        sxy += x * (v - mean);
    }
    let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    [mean - slope * tm, slope]
}

impl lsq::Problem for Gm1Fit<'_> {
    fn n_params(&self) -> usize {
        self.free.len()
    }

    fn n_residuals(&self) -> usize {
        self.traces.iter().map(|t| t.tension.len()).sum()
    }

    fn bounds(&self, j: usize) -> (f64, f64) {
        let (lo, hi) = self.free[j].bounds();
        (lo.ln(), hi.ln())
    }

    type Error = FitError;

    fn stop_requested(&self) -> bool {
        // Latched: the caller's flag is asked until it says stop, not after.
        if self.stopped.load(std::sync::atomic::Ordering::Relaxed) {
            return true;
        }
        let stop = self.stop.is_some_and(|stop| stop());
        if stop {
            self.stopped
                .store(true, std::sync::atomic::Ordering::Relaxed);
        }
        stop
    }

    fn residuals(&self, p: &[f64], r: &mut [f64]) -> Result<(), FitError> {
        let s = self.params_at(p);
        let parts: Vec<Result<Vec<f64>, FitError>> = self
            .traces
            .par_iter()
            .map(|tr| self.trace_residuals(&s, tr).map(|x| x.0))
            .collect();
        let mut k = 0;
        for part in parts {
            let part = part?;
            r[k..k + part.len()].copy_from_slice(&part);
            k += part.len();
        }
        Ok(())
    }
}
