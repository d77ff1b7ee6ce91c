//! Global sensitivity analysis, apart from any model: *designs* say which
//! points of the unit hypercube `[0, 1)^d` to evaluate (the caller maps each
//! coordinate to its input's range and runs the model), *estimators* turn
//! the outputs, in the design's order, into indices. Nothing here runs a
//! model, so the same code serves the mill, a test function, or a cluster
//! job that evaluates the points elsewhere.
//!
//! * [`SaltelliDesign`] and [`sobol_indices`]: first-order and total Sobol
//!   indices from `N (d + 2)` evaluations, the matrices A and B from an
//!   Owen-scrambled Sobol sequence of dimension `2 d` (as SALib's
//!   `saltelli.sample` without second order); first order by Saltelli et al.
//!   (2010, table 2 (b)) with the outputs centred on their mean, total by
//!   Jansen (1999) (the same table (f)); 95 % intervals by bootstrap over the
//!   N base rows (percentile).
//! * [`MorrisDesign`] and [`morris_effects`]: r one-at-a-time trajectories on
//!   a p-level grid with step `Delta = p / (2 (p - 1))` (Morris 1991), the
//!   elementary effects' mean `mu`, mean of absolute values `mu*` (Campolongo,
//!   Cariboni & Saltelli 2007) and standard deviation `sigma`; a bootstrap
//!   interval for `mu*` over trajectories.
//! * [`latin_hypercube`] and [`prcc`]: partial rank correlation coefficients
//!   of each input with the output, controlling for the others, with their
//!   two-sided p-values from Student's t with `n - 2 - (d - 1)` degrees of
//!   freedom (Marino, Hogue, Ray & Kirschner 2008).
//! * [`wilson`]: the Wilson score interval of a proportion.
//!
//! Every random choice comes from a seed: a design and its indices are
//! reproducible bit for bit.

use nalgebra::DMatrix;

/// The errors of this crate.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GsaError {
    /// A size that does not fit the design.
    #[error("{what}: expected {expected}, got {got}")]
    Size {
        /// What was measured.
        what: &'static str,
        /// What the design needs.
        expected: usize,
        /// What was given.
        got: usize,
    },
    /// An output is NaN or infinite.
    #[error("output {index} is not a finite number ({value}); every point of the design needs one")]
    NonFinite {
        /// Position in the design.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A setting out of its range.
    #[error("{what} = {value}: {rule}")]
    Setting {
        /// Which setting.
        what: &'static str,
        /// Its value.
        value: f64,
        /// The rule.
        rule: &'static str,
    },
    /// The outputs do not vary: no index can be formed.
    #[error("the outputs have zero variance: every point gave the same value")]
    NoVariance,
}

/// Dimensions the Sobol sequence provides for a Saltelli design (A and B).
pub const MAX_DIM: usize = sobol_burley::NUM_DIMENSIONS as usize / 2;

/// A small, fast, reproducible generator (SplitMix64).
#[derive(Debug, Clone)]
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in 0..n.
    fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
}

fn check_finite(y: &[f64]) -> Result<(), GsaError> {
    match y.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(GsaError::NonFinite {
            index,
            value: y[index],
        }),
        None => Ok(()),
    }
}

fn check_len(what: &'static str, expected: usize, got: usize) -> Result<(), GsaError> {
    if expected == got {
        Ok(())
    } else {
        Err(GsaError::Size {
            what,
            expected,
            got,
        })
    }
}

/// Per estimate, the 95 % percentile interval of its bootstrap values (the
/// estimate itself where there are none).
fn intervals(estimates: &[f64], boot: &mut [Vec<f64>]) -> Vec<[f64; 2]> {
    boot.iter_mut()
        .zip(estimates)
        .map(|(b, e)| {
            if b.is_empty() {
                [*e, *e]
            } else {
                percentile_95(b)
            }
        })
        .collect()
}

/// The 2.5 % and 97.5 % points of `values` (sorted in place).
fn percentile_95(values: &mut [f64]) -> [f64; 2] {
    values.sort_by(f64::total_cmp);
    let at = |q: f64| {
        let k = ((values.len() - 1) as f64 * q).round() as usize;
        values[k]
    };
    [at(0.025), at(0.975)]
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// A Saltelli design: `n` base rows, `d` inputs, `n (d + 2)` points.
#[derive(Debug, Clone, PartialEq)]
pub struct SaltelliDesign {
    n: usize,
    d: usize,
    seed: u32,
}

impl SaltelliDesign {
    /// `n` base rows (a power of two keeps the Sobol sequence balanced) for
    /// `d` inputs (1 ..= [`MAX_DIM`]); `seed` scrambles the sequence.
    pub fn new(n: usize, d: usize, seed: u32) -> Result<Self, GsaError> {
        if d == 0 || d > MAX_DIM {
            return Err(GsaError::Setting {
                what: "inputs",
                value: d as f64,
                rule: "a Saltelli design takes 1 to 128 inputs",
            });
        }
        if n < 2 || n > u32::MAX as usize {
            return Err(GsaError::Setting {
                what: "base rows",
                value: n as f64,
                rule: "needs at least 2 base rows (and fewer than 2^32)",
            });
        }
        Ok(Self { n, d, seed })
    }

    /// Base rows.
    pub fn base_rows(&self) -> usize {
        self.n
    }

    /// Inputs.
    pub fn inputs(&self) -> usize {
        self.d
    }

    /// Points to evaluate: `n (d + 2)`.
    pub fn len(&self) -> usize {
        self.n * (self.d + 2)
    }

    /// Whether the design is empty (never: `n >= 2`).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The `k`-th point (0 ..`len()`), in evaluation order: base row `i =
    /// k / (d + 2)` gives `A_i`, `B_i`, then `AB_i^(j)` for `j = 0..d` (A_i
    /// with input j from B_i).
    pub fn point(&self, k: usize) -> Vec<f64> {
        let (i, r) = (k / (self.d + 2), k % (self.d + 2));
        let coord = |dim: usize| f64::from(sobol_burley::sample(i as u32, dim as u32, self.seed));
        match r {
            0 => (0..self.d).map(coord).collect(),
            1 => (0..self.d).map(|j| coord(self.d + j)).collect(),
            _ => {
                let jb = r - 2;
                (0..self.d)
                    .map(|j| if j == jb { coord(self.d + j) } else { coord(j) })
                    .collect()
            }
        }
    }
}

/// First-order and total Sobol indices with 95 % bootstrap intervals.
#[derive(Debug, Clone, PartialEq)]
pub struct SobolIndices {
    /// First-order index of each input, `S_j = V_j / V`.
    pub first: Vec<f64>,
    /// Its interval.
    pub first_ci: Vec<[f64; 2]>,
    /// Total index of each input, `S_Tj = E_j / V`.
    pub total: Vec<f64>,
    /// Its interval.
    pub total_ci: Vec<[f64; 2]>,
    /// The output variance `V` (of A and B together).
    pub variance: f64,
}

/// The indices of the base rows `rows` (with repetition, for the bootstrap).
/// First-order and total indices, and the output variance they divide by.
fn sobol_of(d: usize, y: &[f64], rows: &[usize]) -> Option<(Vec<f64>, Vec<f64>, f64)> {
    let w = d + 2;
    let fa = |i: usize| y[i * w];
    let fb = |i: usize| y[i * w + 1];
    let fab = |i: usize, j: usize| y[i * w + 2 + j];
    let n = rows.len() as f64;
    let all: Vec<f64> = rows.iter().flat_map(|&i| [fa(i), fb(i)]).collect();
    let m = mean(&all);
    let var = all.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (all.len() as f64 - 1.0);
    if !(var > 0.0) {
        return None;
    }
    let mut first = Vec::with_capacity(d);
    let mut total = Vec::with_capacity(d);
    for j in 0..d {
        // Saltelli et al. 2010, table 2 (b): V_j = mean(f(B) (f(AB_j) - f(A))),
        // with f(B) centred on the outputs' mean: the same expectation (E f(AB_j)
        // = E f(A)), but a variance that no longer grows with the mean, which
        // for outputs far from 0 (a chewing metric of 2 mm varying by 0.1)
        // is the difference between a usable estimate and noise.
        let vj = rows
            .iter()
            .map(|&i| (fb(i) - m) * (fab(i, j) - fa(i)))
            .sum::<f64>()
            / n;
        // Jansen 1999 (table 2 (f)): E_j = mean((f(A) - f(AB_j))^2) / 2.
        let ej = rows
            .iter()
            .map(|&i| (fa(i) - fab(i, j)).powi(2))
            .sum::<f64>()
            / (2.0 * n);
        first.push(vj / var);
        total.push(ej / var);
    }
    Some((first, total, var))
}

/// Sobol indices from the outputs `y` of every point of `design`, in its
/// order; `bootstrap` resamples of the base rows (seeded) give the 95 %
/// intervals (0: intervals collapse to the estimate).
pub fn sobol_indices(
    design: &SaltelliDesign,
    y: &[f64],
    bootstrap: usize,
    seed: u64,
) -> Result<SobolIndices, GsaError> {
    check_len("outputs of the Saltelli design", design.len(), y.len())?;
    check_finite(y)?;
    sobol_over(design, y, (0..design.n).collect(), bootstrap, seed)
}

/// [`sobol_indices`] of an output defined at some points only (`NaN`
/// elsewhere): over the base rows whose `d + 2` points all have a value
/// (complete cases; the caller reports how many were left out, since a
/// row's absence can depend on the inputs). Also returns the rows used.
pub fn sobol_indices_complete(
    design: &SaltelliDesign,
    y: &[f64],
    bootstrap: usize,
    seed: u64,
) -> Result<(SobolIndices, usize), GsaError> {
    check_len("outputs of the Saltelli design", design.len(), y.len())?;
    let w = design.d + 2;
    let rows: Vec<usize> = (0..design.n)
        .filter(|&i| y[i * w..(i + 1) * w].iter().all(|v| v.is_finite()))
        .collect();
    if rows.len() < 2 {
        return Err(GsaError::Size {
            what: "complete base rows (every point with a value)",
            expected: 2,
            got: rows.len(),
        });
    }
    let used = rows.len();
    Ok((sobol_over(design, y, rows, bootstrap, seed)?, used))
}

/// The indices over the base rows `rows`, bootstrapped over them.
fn sobol_over(
    design: &SaltelliDesign,
    y: &[f64],
    rows: Vec<usize>,
    bootstrap: usize,
    seed: u64,
) -> Result<SobolIndices, GsaError> {
    let d = design.d;
    let (first, total, variance) = sobol_of(d, y, &rows).ok_or(GsaError::NoVariance)?;
    let mut rng = Rng(seed);
    let mut fs: Vec<Vec<f64>> = vec![Vec::with_capacity(bootstrap); d];
    let mut ts: Vec<Vec<f64>> = vec![Vec::with_capacity(bootstrap); d];
    let mut sample = vec![0usize; rows.len()];
    for _ in 0..bootstrap {
        for s in sample.iter_mut() {
            *s = rows[rng.below(rows.len())];
        }
        if let Some((f, t, _)) = sobol_of(d, y, &sample) {
            for j in 0..d {
                fs[j].push(f[j]);
                ts[j].push(t[j]);
            }
        }
    }
    Ok(SobolIndices {
        first_ci: intervals(&first, &mut fs),
        total_ci: intervals(&total, &mut ts),
        first,
        total,
        variance,
    })
}

/// One Morris trajectory: its `d + 1` points, and the input moved at each
/// step with its signed step.
type Trajectory = (Vec<Vec<f64>>, Vec<(usize, f64)>);

/// A Morris design: `r` trajectories of `d + 1` points on a `levels`-level grid.
#[derive(Debug, Clone, PartialEq)]
pub struct MorrisDesign {
    d: usize,
    delta: f64,
    trajectories: Vec<Trajectory>,
}

impl MorrisDesign {
    /// `r` trajectories for `d` inputs on a grid of `levels` (even, >= 2)
    /// levels, seeded.
    pub fn new(r: usize, d: usize, levels: usize, seed: u64) -> Result<Self, GsaError> {
        if levels < 2 || levels % 2 != 0 {
            return Err(GsaError::Setting {
                what: "levels",
                value: levels as f64,
                rule: "the Morris grid needs an even number of levels, at least 2 (e.g. 4)",
            });
        }
        if r < 2 || d == 0 {
            return Err(GsaError::Setting {
                what: "trajectories",
                value: r as f64,
                rule: "needs at least 2 trajectories and 1 input",
            });
        }
        let p = levels as f64;
        let delta = p / (2.0 * (p - 1.0));
        let mut rng = Rng(seed);
        let trajectories = (0..r)
            .map(|_| {
                // Base values on the lower half of the grid, so that +Delta stays inside.
                let mut x: Vec<f64> = (0..d)
                    .map(|_| rng.below(levels / 2) as f64 / (p - 1.0))
                    .collect();
                let up: Vec<bool> = (0..d).map(|_| rng.uniform() < 0.5).collect();
                for (v, u) in x.iter_mut().zip(&up) {
                    if !u {
                        *v += delta;
                    }
                }
                let mut order: Vec<usize> = (0..d).collect();
                for i in (1..d).rev() {
                    order.swap(i, rng.below(i + 1));
                }
                let mut points = vec![x.clone()];
                let mut steps = Vec::with_capacity(d);
                for &j in &order {
                    let s = if up[j] { delta } else { -delta };
                    x[j] += s;
                    points.push(x.clone());
                    steps.push((j, s));
                }
                (points, steps)
            })
            .collect();
        Ok(Self {
            d,
            delta,
            trajectories,
        })
    }

    /// The grid step `Delta`.
    pub fn delta(&self) -> f64 {
        self.delta
    }

    /// Points to evaluate: `r (d + 1)`.
    pub fn len(&self) -> usize {
        self.trajectories.len() * (self.d + 1)
    }

    /// Whether the design is empty (never).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The `k`-th point, trajectory by trajectory.
    pub fn point(&self, k: usize) -> Vec<f64> {
        self.trajectories[k / (self.d + 1)].0[k % (self.d + 1)].clone()
    }
}

/// Morris's screening measures per input.
#[derive(Debug, Clone, PartialEq)]
pub struct MorrisEffects {
    /// Mean of the elementary effects.
    pub mu: Vec<f64>,
    /// Mean of their absolute values.
    pub mu_star: Vec<f64>,
    /// Their standard deviation (interactions or nonlinearity).
    pub sigma: Vec<f64>,
    /// 95 % bootstrap interval of `mu*` over trajectories.
    pub mu_star_ci: Vec<[f64; 2]>,
}

/// Morris measures from the outputs `y` of every point of `design`.
pub fn morris_effects(
    design: &MorrisDesign,
    y: &[f64],
    bootstrap: usize,
    seed: u64,
) -> Result<MorrisEffects, GsaError> {
    check_len("outputs of the Morris design", design.len(), y.len())?;
    check_finite(y)?;
    let d = design.d;
    // ee[t][j]: the elementary effect of input j in trajectory t.
    let ee: Vec<Vec<f64>> = design
        .trajectories
        .iter()
        .enumerate()
        .map(|(t, (_, steps))| {
            let yt = &y[t * (d + 1)..(t + 1) * (d + 1)];
            let mut e = vec![0.0; d];
            for (k, &(j, s)) in steps.iter().enumerate() {
                e[j] = (yt[k + 1] - yt[k]) / s;
            }
            e
        })
        .collect();
    let r = ee.len();
    let col = |j: usize, rows: &[usize]| -> Vec<f64> { rows.iter().map(|&t| ee[t][j]).collect() };
    let all: Vec<usize> = (0..r).collect();
    let mut mu = Vec::with_capacity(d);
    let mut mu_star = Vec::with_capacity(d);
    let mut sigma = Vec::with_capacity(d);
    for j in 0..d {
        let c = col(j, &all);
        let m = mean(&c);
        mu.push(m);
        mu_star.push(c.iter().map(|v| v.abs()).sum::<f64>() / r as f64);
        sigma.push((c.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (r as f64 - 1.0)).sqrt());
    }
    let mut rng = Rng(seed);
    let mut boot: Vec<Vec<f64>> = vec![Vec::with_capacity(bootstrap); d];
    let mut sample = vec![0usize; r];
    for _ in 0..bootstrap {
        for s in sample.iter_mut() {
            *s = rng.below(r);
        }
        for (j, b) in boot.iter_mut().enumerate() {
            b.push(col(j, &sample).iter().map(|v| v.abs()).sum::<f64>() / r as f64);
        }
    }
    let mu_star_ci = intervals(&mu_star, &mut boot);
    Ok(MorrisEffects {
        mu,
        mu_star,
        sigma,
        mu_star_ci,
    })
}

/// A Latin hypercube of `n` points in `[0, 1)^d`: one point in each of the
/// `n` strata of every input, strata shuffled, seeded.
pub fn latin_hypercube(n: usize, d: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = Rng(seed);
    let mut cols: Vec<Vec<f64>> = Vec::with_capacity(d);
    for _ in 0..d {
        let mut c: Vec<f64> = (0..n)
            .map(|k| (k as f64 + rng.uniform()) / n as f64)
            .collect();
        for i in (1..n).rev() {
            c.swap(i, rng.below(i + 1));
        }
        cols.push(c);
    }
    (0..n)
        .map(|i| cols.iter().map(|c| c[i]).collect())
        .collect()
}

/// Ranks from 1, ties given their average rank.
fn ranks(v: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
    let mut out = vec![0.0; v.len()];
    let mut k = 0;
    while k < idx.len() {
        let mut m = k;
        while m + 1 < idx.len() && v[idx[m + 1]] == v[idx[k]] {
            m += 1;
        }
        let r = (k + m) as f64 / 2.0 + 1.0;
        for &i in &idx[k..=m] {
            out[i] = r;
        }
        k = m + 1;
    }
    out
}

/// Partial rank correlation coefficients with their p-values.
#[derive(Debug, Clone, PartialEq)]
pub struct Prcc {
    /// PRCC of each input with the output.
    pub r: Vec<f64>,
    /// Two-sided p-value of each (H0: no partial rank correlation).
    pub p: Vec<f64>,
    /// 95 % bootstrap percentile interval of each ([`prcc_bootstrap`];
    /// empty from [`prcc`] alone).
    pub ci: Vec<[f64; 2]>,
}

/// [`prcc`] with 95 % bootstrap intervals: `resamples` resamples of the
/// samples with replacement (seeded), the ranks recomputed in each.
pub fn prcc_bootstrap(
    x: &[Vec<f64>],
    y: &[f64],
    resamples: usize,
    seed: u64,
) -> Result<Prcc, GsaError> {
    let mut out = prcc(x, y)?;
    let d = out.r.len();
    let n = x.len();
    let mut rng = Rng(seed);
    let mut boot: Vec<Vec<f64>> = vec![Vec::with_capacity(resamples); d];
    // A resample borrows its rows: no copy of the inputs per resample.
    let (mut xs, mut ys): (Vec<&[f64]>, Vec<f64>) = (Vec::with_capacity(n), Vec::with_capacity(n));
    let mut seen = vec![false; n];
    let mut valid = 0;
    for _ in 0..resamples {
        xs.clear();
        ys.clear();
        seen.fill(false);
        for _ in 0..n {
            let k = rng.below(n);
            seen[k] = true;
            xs.push(&x[k]);
            ys.push(y[k]);
        }
        // A resample with too few distinct samples has singular rank
        // correlations (about 63 % of the samples are distinct): it
        // carries no estimate, and neither does a non-finite one.
        if seen.iter().filter(|s| **s).count() < d + 3 {
            continue;
        }
        if let Ok(b) = prcc_values(&xs, &ys) {
            if b.iter().all(|r| r.is_finite()) {
                valid += 1;
                for (v, r) in boot.iter_mut().zip(b) {
                    v.push(r);
                }
            }
        }
    }
    // Intervals from fewer than half the resamples would be those of a
    // selected subset: none, rather than a biased one.
    out.ci = if valid * 2 >= resamples && valid > 0 {
        intervals(&out.r, &mut boot)
    } else {
        Vec::new()
    };
    Ok(out)
}

/// PRCC of every input (`x[i][j]`: input j of sample i) with `y`: the
/// correlation of the ranks of `x_j` and of `y` after both are regressed
/// linearly on the ranks of the other inputs, computed from the inverse of
/// the rank correlation matrix. Needs more samples than inputs + 2.
pub fn prcc(x: &[Vec<f64>], y: &[f64]) -> Result<Prcc, GsaError> {
    use statrs::distribution::{ContinuousCDF, StudentsT};
    let r = prcc_values(x, y)?;
    let (n, d) = (x.len(), r.len());
    let dof = (n - 2 - (d - 1)) as f64;
    let t_dist = StudentsT::new(0.0, 1.0, dof).map_err(|_| GsaError::Setting {
        what: "degrees of freedom",
        value: dof,
        rule: "must be positive",
    })?;
    let p = r
        .iter()
        .map(|rj| {
            let t = rj * (dof / (1.0 - rj * rj).max(f64::MIN_POSITIVE)).sqrt();
            (2.0 * (1.0 - t_dist.cdf(t.abs()))).clamp(0.0, 1.0)
        })
        .collect();
    Ok(Prcc {
        r,
        p,
        ci: Vec::new(),
    })
}

/// The PRCC values of [`prcc`].
fn prcc_values<R: AsRef<[f64]>>(x: &[R], y: &[f64]) -> Result<Vec<f64>, GsaError> {
    let n = x.len();
    check_len("outputs of the sample", n, y.len())?;
    check_finite(y)?;
    let d = x.first().map_or(0, |r| r.as_ref().len());
    if n < d + 3 {
        return Err(GsaError::Size {
            what: "samples for a PRCC (at least inputs + 3)",
            expected: d + 3,
            got: n,
        });
    }
    for row in x {
        check_len("inputs of a sample", d, row.as_ref().len())?;
    }
    let mut cols: Vec<Vec<f64>> = (0..d)
        .map(|j| ranks(&x.iter().map(|r| r.as_ref()[j]).collect::<Vec<_>>()))
        .collect();
    cols.push(ranks(y));
    let k = d + 1;
    // The centred ranks, one column per input and the output: their cross
    // products (one matrix product, the cost of a bootstrap resample).
    let mut centred = DMatrix::<f64>::zeros(n, k);
    for (j, col) in cols.iter().enumerate() {
        let m = mean(col);
        for (i, v) in col.iter().enumerate() {
            centred[(i, j)] = v - m;
        }
    }
    let c = centred.tr_mul(&centred);
    if !(c[(d, d)] > 0.0) {
        return Err(GsaError::NoVariance);
    }
    let inv = c.clone().try_inverse().ok_or(GsaError::Setting {
        what: "inputs",
        value: d as f64,
        rule: "the inputs' ranks are collinear (an input constant, or two equal)",
    })?;
    Ok((0..d)
        .map(|j| (-inv[(j, d)] / (inv[(j, j)] * inv[(d, d)]).sqrt()).clamp(-1.0, 1.0))
        .collect())
}

/// The Wilson score interval of `successes` out of `n` at normal quantile
/// `z` (1.96 for 95 %); `[0, 1]` when `n` is 0.
pub fn wilson(successes: usize, n: usize, z: f64) -> [f64; 2] {
    if n == 0 {
        return [0.0, 1.0];
    }
    let (k, n) = (successes as f64, n as f64);
    let ph = k / n;
    let den = 1.0 + z * z / n;
    let centre = (ph + z * z / (2.0 * n)) / den;
    let half = z * (ph * (1.0 - ph) / n + z * z / (4.0 * n * n)).sqrt() / den;
    [(centre - half).max(0.0), (centre + half).min(1.0)]
}
