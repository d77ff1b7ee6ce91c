//! A sweep file's schema ([`SweepSpec`]): the design, the swept parameters
//! and their scales, the claim, the base configs it runs on.

use super::*;

/// How the runs are chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Design {
    /// Every combination of the parameters' `values` (or `steps` evenly spaced over `range`).
    Grid,
    /// A Latin hypercube of `samples` points over the parameters' `range`s,
    /// seeded; analysed by PRCC.
    Lhs,
    /// A Saltelli design of `samples` base rows (`samples (d + 2)` runs)
    /// over the `range`s, for Sobol indices (crate `gsa`).
    Sobol,
    /// `samples` Morris trajectories (`samples (d + 1)` runs) on a grid of
    /// `levels` levels over the `range`s, for screening.
    Morris,
}

/// One swept parameter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweptParam {
    /// Config path, e.g. `muscles.gm1.f_max`.
    pub path: String,
    /// Grid values (grid design).
    #[serde(default)]
    pub values: Option<Vec<f64>>,
    /// Lower and upper bound (LHS; grid with `steps`).
    #[serde(default)]
    pub range: Option<[f64; 2]>,
    /// Number of evenly spaced grid values over `range`.
    #[serde(default)]
    pub steps: Option<usize>,
    /// Lower and upper bound as factors of the base configs' value (LHS,
    /// Sobol, Morris; instead of `range`): `[0.5, 2.0]` is half to twice it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub factor: Option<[f64; 2]>,
    /// Lower and upper bound as offsets added to the base configs' value
    /// (instead of `range`): `[-0.5, 0.5]` is within 0.5 of it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shift: Option<[f64; 2]>,
    /// How values are spread over the range: `log` (evenly in the
    /// logarithm: as many samples below the range's geometric middle as
    /// above it) or `linear`. Default: `log` for a `factor` range (a
    /// multiplicative uncertainty), `linear` for `range` and `shift`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale: Option<Scale>,
    /// Where the range comes from (a citation, or "assumed" and why);
    /// required by `cargo xtask robustness`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<String>,
}

/// How a swept parameter's values are spread over its range.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Scale {
    /// Evenly in the value.
    Linear,
    /// Evenly in the logarithm of the value (both bounds > 0): the median of
    /// a uniform draw is the geometric middle `sqrt(lo hi)`.
    Log,
}

impl SweptParam {
    /// The scale in effect ([`SweptParam::scale`] and its default).
    pub fn scale(&self) -> Scale {
        self.scale.unwrap_or(if self.factor.is_some() {
            Scale::Log
        } else {
            Scale::Linear
        })
    }

    /// The value at `u` in [0, 1] of the range `r`, on this parameter's scale.
    pub fn at(&self, r: [f64; 2], u: f64) -> f64 {
        match self.scale() {
            Scale::Linear => r[0] + (r[1] - r[0]) * u,
            Scale::Log => r[0] * (r[1] / r[0]).powf(u),
        }
    }
}

/// The claim a paired sweep tests in every run: the second pattern's
/// `metric` exceeds the first's by more than `min_relative` of it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Claim {
    /// A chewing metric (default: the seed's, forward movement while closed).
    #[serde(default = "seed_claim_metric")]
    pub metric: String,
    /// Smallest relative increase that counts as the claim holding (default 0).
    #[serde(default)]
    pub min_relative: f64,
    /// Other closed criteria (`closed_gap_change`, mm, increasing) at which
    /// every sample also measures the claim, from the same runs: the
    /// columns `effect@<c>` and `holds@<c>`. The criterion is the analysis's,
    /// not the animal's, so a robustness analysis reports the claim as a
    /// function of it instead of sampling it with the biology.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub criteria: Vec<f64>,
}

pub(super) fn seed_claim_metric() -> String {
    "forward_while_closed".to_owned()
}

impl Default for Claim {
    fn default() -> Self {
        Self {
            metric: seed_claim_metric(),
            min_relative: 0.0,
            criteria: Vec::new(),
        }
    }
}

/// A sweep file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// Name (the results file is `<name>.csv`).
    pub name: String,
    /// Burst pattern: a preset name or a file (relative to the sweep file).
    /// Exactly one of `pattern` and `network`.
    #[serde(default)]
    pub pattern: Option<String>,
    /// Network driving the mill: `gastric` (the shipped one) or a file
    /// (relative to the sweep file); its numbers are addressed as `network.`.
    #[serde(default)]
    pub network: Option<String>,
    /// Two patterns (presets or files) run with the same parameters in every
    /// run of the sweep (instead of `pattern`): each row has both runs'
    /// metrics and the [`Claim`]'s effect, second minus first.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub compare: Option<Vec<String>>,
    /// After each run's values are set, scale every muscle's lengths and
    /// `v0` so that it spans its path at rest in that run's geometry (the
    /// rule of `cargo xtask scale-muscles`, [`mill_model::scaling::scale`]); needed
    /// when attachment points or `rest_fraction` are swept. Default false.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub lengths_follow_paths: bool,
    /// With `compare`: the claim tested (default [`Claim::default`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub claim: Option<Claim>,
    /// With `network`: a modulator preset of the network file.
    #[serde(default)]
    pub modulator: Option<String>,
    /// With `network`: sensory feedback on (the intact animal, default) or off.
    #[serde(default = "yes")]
    pub closed_loop: bool,
    /// Simulated time per run, s.
    pub duration: f64,
    /// Grid or LHS.
    pub design: Design,
    /// LHS: number of runs.
    #[serde(default)]
    pub samples: Option<usize>,
    /// LHS, Sobol, Morris: seed.
    #[serde(default)]
    pub seed: u64,
    /// Morris: grid levels (even; default 4).
    #[serde(default)]
    pub levels: Option<usize>,
    /// The swept parameters.
    #[serde(rename = "parameter")]
    pub parameters: Vec<SweptParam>,
    /// Tied paths: each key takes, in every run, the value of the swept
    /// parameter its value names.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub tie: BTreeMap<String, String>,
    /// Solver settings for every run, replacing the model's `[solver]`
    /// (same keys); absent: the model's.
    #[serde(default)]
    pub solver: Option<SolverConfig>,
    /// With `compare`: a pair in which a run fails is run again at the
    /// tighter settings of [`retry_ladder`] before the failure counts
    /// (default true); the row's `solver` names the setting that settled it.
    #[serde(default = "yes", skip_serializing_if = "is_true")]
    pub retry: bool,
}

pub(super) fn is_true(b: &bool) -> bool {
    *b
}

pub(super) fn yes() -> bool {
    true
}

/// The design of a Sobol or Morris sweep on the unit cube.
#[derive(Debug, Clone)]
pub enum UnitDesign {
    /// Saltelli.
    Sobol(gsa::SaltelliDesign),
    /// Morris.
    Morris(gsa::MorrisDesign),
}

/// The base configuration texts a sweep edits.
#[derive(Debug, Clone)]
pub struct BaseConfigs {
    /// The model file.
    pub model: Source,
    /// Geometry.
    pub geometry: Source,
    /// Muscles.
    pub muscles: Source,
    /// The motor input: a burst pattern, or a network driving the mill.
    pub input: InputConfig,
}

/// What drives the runs of a sweep.
#[derive(Debug, Clone)]
pub enum InputConfig {
    /// A burst pattern (`pattern.` paths).
    Pattern(Source),
    /// A network (`network.` paths).
    Network(Source),
    /// Two burst patterns run with the same model (`compare`); their
    /// numbers are not swept.
    Paired(Source, Source),
}

impl InputConfig {
    /// The file head its paths use.
    pub fn head(&self) -> &'static str {
        match self {
            InputConfig::Pattern(_) | InputConfig::Paired(..) => "pattern",
            InputConfig::Network(_) => "network",
        }
    }

    /// The file (the first of a pair).
    pub fn source(&self) -> &Source {
        match self {
            InputConfig::Pattern(s) | InputConfig::Network(s) | InputConfig::Paired(s, _) => s,
        }
    }

    /// Every file's text, for fingerprints.
    pub fn texts(&self) -> Vec<&str> {
        match self {
            InputConfig::Pattern(s) | InputConfig::Network(s) => vec![&s.text],
            InputConfig::Paired(a, b) => vec![&a.text, &b.text],
        }
    }
}

impl BaseConfigs {
    /// The shipped model, geometry and muscle files with `pattern`.
    pub fn shipped(pattern: Source) -> Result<Self, SweepError> {
        Self::shipped_with(InputConfig::Pattern(pattern))
    }

    /// The shipped model, geometry and muscle files with `input`.
    pub fn shipped_with(input: InputConfig) -> Result<Self, SweepError> {
        use mill_model::geometry::shipped_file;
        Ok(Self {
            model: shipped_file("default.toml")?,
            geometry: shipped_file("geometry.toml")?,
            muscles: shipped_file("muscles.toml")?,
            input,
        })
    }

    /// The file a config path's head addresses.
    pub(super) fn file(&self, head: &str) -> Option<&Source> {
        match head {
            "model" => Some(&self.model),
            "geometry" => Some(&self.geometry),
            "muscles" => Some(&self.muscles),
            h if h == self.input.head() && !matches!(self.input, InputConfig::Paired(..)) => {
                Some(self.input.source())
            }
            _ => None,
        }
    }
}

/// The metrics columns of a row, after the run index and the parameters.
pub const METRICS: [&str; 13] = [
    "complete",
    "cycles",
    "forward_excursion",
    "gap_open",
    "gap_closed",
    "closure_phase",
    "forward_while_closed",
    "cut_and_grind",
    "squeeze",
    "other",
    "steps",
    "rhs_evals",
    "error",
];

impl SweepSpec {
    /// Checks the spec; errors name `file` and the key.
    pub fn validate(&self, file: &str) -> Result<(), SweepError> {
        mill_model::config::check_name(file, "name", &self.name)?;
        mill_model::config::positive(file, "duration", self.duration, "s")?;
        if self.parameters.is_empty() {
            return Err(
                invalid(file, "parameter", "[]", "needs at least one [[parameter]]").into(),
            );
        }
        let input_head = match (&self.pattern, &self.network, &self.compare) {
            (Some(_), None, None) => "pattern",
            (None, Some(_), None) => "network",
            (None, None, Some(_)) => "compare",
            _ => {
                return Err(invalid(
                    file,
                    "pattern",
                    "",
                    "a sweep needs exactly one of `pattern` (a preset or file), `network`, and \
                     `compare` (two patterns)",
                )
                .into());
            }
        };
        if let Some(pair) = &self.compare {
            let labels = self.labels();
            if pair.len() != 2 || labels[0] == labels[1] {
                return Err(invalid(
                    file,
                    "compare",
                    format!("{pair:?}"),
                    "needs two patterns with different names, e.g. [\"spontaneous\", \"proctolin\"]",
                ).into());
            }
            for l in &labels {
                mill_model::config::check_name(file, "compare", l)?;
            }
        }
        if let Some(claim) = &self.claim {
            if self.compare.is_none() {
                return Err(invalid(
                    file,
                    "claim",
                    "",
                    "belongs to a sweep that compares two patterns (`compare`)",
                )
                .into());
            }
            if !CLAIM_METRICS.contains(&claim.metric.as_str()) {
                return Err(invalid(
                    file,
                    "claim.metric",
                    &claim.metric,
                    &format!("must be one of {}", CLAIM_METRICS.join(", ")),
                )
                .into());
            }
            if !claim.min_relative.is_finite() {
                return Err(invalid(
                    file,
                    "claim.min_relative",
                    claim.min_relative,
                    "must be finite",
                )
                .into());
            }
            let c = &claim.criteria;
            if c.len() > MAX_CRITERIA
                || c.iter().any(|x| !(x.is_finite() && *x > 0.0))
                || c.windows(2).any(|w| w[0] >= w[1])
            {
                return Err(invalid(
                    file,
                    "claim.criteria",
                    format!("{c:?}"),
                    &format!(
                        "must be at most {MAX_CRITERIA} finite values of `closed_gap_change` > 0 mm, \
                         increasing"
                    ),
                ).into());
            }
            if !c.is_empty() && claim.metric != "forward_while_closed" {
                return Err(invalid(
                    file,
                    "claim.criteria",
                    format!("{c:?}"),
                    "the closed criterion varies `forward_while_closed` only",
                )
                .into());
            }
        }
        if input_head != "pattern" && self.modulator.is_some() {
            return Err(invalid(
                file,
                "modulator",
                self.modulator.as_deref().unwrap_or(""),
                "a modulator preset belongs to a `network` sweep (a pattern preset already is one)",
            )
            .into());
        }
        let check = |key: &str, path: &str| -> Result<(), SweepError> {
            check_path(file, path).map_err(|_| {
                invalid(
                    file,
                    key,
                    path,
                    "must be a config path <file>.<key>... with <file> one of model, geometry, muscles, and pattern or network (whichever drives this sweep)",
                )
            })?;
            let head = split(path).0;
            if !matches!(
                head,
                "model" | "geometry" | "muscles" | "pattern" | "network"
            ) {
                return Err(invalid(
                    file,
                    key,
                    path,
                    "a sweep sets the model, geometry, muscles and its pattern or network",
                )
                .into());
            }
            if input_head == "compare" && matches!(head, "pattern" | "network") {
                return Err(invalid(
                    file,
                    key,
                    path,
                    "a sweep that compares two patterns sets the model, geometry and muscles; \
                     the patterns' numbers are what is compared, not swept",
                )
                .into());
            }
            if matches!(head, "pattern" | "network") && head != input_head {
                return Err(invalid(
                    file,
                    key,
                    path,
                    &format!("this sweep is driven by a {input_head}, not a {head}"),
                )
                .into());
            }
            Ok(())
        };
        for (i, p) in self.parameters.iter().enumerate() {
            let key = |k: &str| format!("parameter[{i}].{k}");
            check(&key("path"), &p.path)?;
            if self.parameters[..i].iter().any(|q| q.path == p.path) {
                return Err(invalid(file, &key("path"), &p.path, "is swept twice").into());
            }
            for (name, r) in [("range", p.range), ("factor", p.factor), ("shift", p.shift)] {
                if let Some(r) = r {
                    if !(r[0].is_finite() && r[1].is_finite() && r[0] < r[1]) {
                        return Err(invalid(
                            file,
                            &key(name),
                            format!("{r:?}"),
                            "needs finite lower < upper",
                        )
                        .into());
                    }
                }
            }
            if p.scale.is_some() && p.values.is_some() {
                return Err(invalid(
                    file,
                    &key("scale"),
                    "",
                    "belongs to a `range` or `factor`; a grid of `values` runs them as given",
                )
                .into());
            }
            if p.scale() == Scale::Log {
                for (name, r) in [("range", p.range), ("factor", p.factor), ("shift", p.shift)] {
                    if let Some(r) = r.filter(|r| name != "shift" && r[0] <= 0.0) {
                        return Err(invalid(
                            file,
                            &key(name),
                            format!("{r:?}"),
                            "a log-scaled range needs both bounds > 0 (or `scale = \"linear\"`)",
                        )
                        .into());
                    }
                }
            }
            let given = [
                p.range.is_some(),
                p.values.is_some(),
                p.factor.is_some(),
                p.shift.is_some(),
            ];
            if given.iter().filter(|g| **g).count() > 1 {
                return Err(invalid(
                    file,
                    &key("range"),
                    "",
                    "give one of `range`, `values`, `factor` (times the base value) and \
                     `shift` (added to the base value)",
                )
                .into());
            }
            match self.design {
                Design::Grid => {
                    if p.factor.is_some() || p.shift.is_some() {
                        return Err(invalid(
                            file,
                            &key("factor"),
                            "",
                            "a grid takes `values`, or `range` and `steps`",
                        )
                        .into());
                    }
                    let ok = p
                        .values
                        .as_ref()
                        .is_some_and(|v| !v.is_empty() && v.iter().all(|x| x.is_finite()))
                        || (p.range.is_some() && p.steps.is_some_and(|s| s >= 2));
                    if !ok {
                        return Err(invalid(
                            file,
                            &key("values"),
                            "",
                            "a grid parameter needs finite `values`, or `range` and `steps` >= 2",
                        )
                        .into());
                    }
                }
                Design::Lhs | Design::Sobol | Design::Morris => {
                    if p.range.is_none() && p.factor.is_none() && p.shift.is_none() {
                        return Err(invalid(
                            file,
                            &key("range"),
                            "",
                            "a parameter of an LHS, Sobol or Morris design needs a `range` \
                             (or `factor` or `shift`, relative to its base value)",
                        )
                        .into());
                    }
                }
            }
        }
        for (target, source) in &self.tie {
            let key = format!("tie.\"{target}\"");
            check(&key, target)?;
            if self.parameters.iter().any(|p| &p.path == target) {
                return Err(invalid(
                    file,
                    &key,
                    source,
                    "is swept itself; a tied path follows a swept one",
                )
                .into());
            }
            if !self.parameters.iter().any(|p| &p.path == source) {
                return Err(invalid(
                    file,
                    &key,
                    source,
                    "must name one of the swept parameters' paths",
                )
                .into());
            }
        }
        if let Some(solver) = &self.solver {
            solver.validate(file, "solver")?;
        }
        let need = match self.design {
            Design::Grid => 0,
            Design::Lhs => 1,
            Design::Sobol | Design::Morris => 2,
        };
        if need > 0 && self.samples.is_none_or(|s| s < need) {
            return Err(invalid(
                file,
                "samples",
                self.samples.map_or(String::new(), |s| s.to_string()),
                match self.design {
                    Design::Lhs => "an LHS design needs `samples` > 0",
                    Design::Sobol => {
                        "a Sobol design needs `samples` >= 2 base rows (a power of two, e.g. 1024)"
                    }
                    _ => "a Morris design needs `samples` >= 2 trajectories (e.g. 20)",
                },
            )
            .into());
        }
        if self.design == Design::Sobol && self.parameters.len() > gsa::MAX_DIM {
            return Err(invalid(
                file,
                "parameter",
                self.parameters.len(),
                "a Sobol design takes at most 128 parameters",
            )
            .into());
        }
        if let Some(l) = self.levels {
            if self.design != Design::Morris || l < 2 || l % 2 != 0 {
                return Err(invalid(
                    file,
                    "levels",
                    l,
                    "belongs to a Morris design and must be even and >= 2 (e.g. 4)",
                )
                .into());
            }
        }
        Ok(())
    }

    /// The parameter values of every run, in run order (deterministic).
    pub fn runs(&self) -> Vec<Vec<f64>> {
        match self.design {
            Design::Grid => {
                let axes: Vec<Vec<f64>> = self
                    .parameters
                    .iter()
                    .map(|p| match (&p.values, p.range, p.steps) {
                        (Some(v), _, _) => v.clone(),
                        (None, Some(r), Some(n)) => (0..n)
                            .map(|k| round12(p.at(r, k as f64 / (n - 1) as f64)))
                            .collect(),
                        _ => vec![],
                    })
                    .collect();
                let total: usize = axes.iter().map(Vec::len).product();
                (0..total)
                    .map(|mut idx| {
                        // The last parameter varies fastest.
                        let mut row = vec![0.0; axes.len()];
                        for (k, axis) in axes.iter().enumerate().rev() {
                            row[k] = axis[idx % axis.len()];
                            idx /= axis.len();
                        }
                        row
                    })
                    .collect()
            }
            Design::Lhs => {
                let n = self.samples.unwrap_or(0);
                let mut rng = SplitMix64(self.seed);
                let mut cols: Vec<Vec<f64>> = Vec::new();
                for p in &self.parameters {
                    let r = p.range.unwrap_or([0.0, 1.0]);
                    // One point in each of n strata, then shuffled (Fisher-Yates).
                    let mut col: Vec<f64> = (0..n)
                        .map(|k| p.at(r, (k as f64 + rng.uniform()) / n as f64))
                        .collect();
                    for i in (1..n).rev() {
                        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
                        col.swap(i, j);
                    }
                    cols.push(col);
                }
                (0..n)
                    .map(|i| cols.iter().map(|c| c[i]).collect())
                    .collect()
            }
            Design::Sobol | Design::Morris => {
                let points: Vec<Vec<f64>> = match self.unit_design() {
                    Some(UnitDesign::Sobol(d)) => (0..d.len()).map(|k| d.point(k)).collect(),
                    Some(UnitDesign::Morris(d)) => (0..d.len()).map(|k| d.point(k)).collect(),
                    None => Vec::new(),
                };
                points
                    .into_iter()
                    .map(|u| {
                        u.iter()
                            .zip(&self.parameters)
                            .map(|(x, p)| p.at(p.range.unwrap_or([0.0, 1.0]), *x))
                            .collect()
                    })
                    .collect()
            }
        }
    }

    /// The design on the unit cube of a Sobol or Morris sweep (`None` for the
    /// others, or settings `validate` refuses).
    pub fn unit_design(&self) -> Option<UnitDesign> {
        let d = self.parameters.len();
        let n = self.samples.unwrap_or(0);
        // The Sobol sequence takes a 32-bit seed: fold the 64 bits.
        let seed32 = (self.seed ^ (self.seed >> 32)) as u32;
        match self.design {
            Design::Sobol => gsa::SaltelliDesign::new(n, d, seed32)
                .ok()
                .map(UnitDesign::Sobol),
            Design::Morris => gsa::MorrisDesign::new(n, d, self.levels.unwrap_or(4), self.seed)
                .ok()
                .map(UnitDesign::Morris),
            _ => None,
        }
    }

    /// The overrides of one run: its parameter values and the ties.
    pub fn overrides(&self, values: &[f64]) -> Overrides {
        let mut list: Vec<Override> = self
            .parameters
            .iter()
            .zip(values)
            .map(|(p, v)| Override::number(&p.path, *v))
            .collect();
        for (target, source) in &self.tie {
            if let Some(k) = self.parameters.iter().position(|p| &p.path == source) {
                list.push(Override::number(target, values[k]));
            }
        }
        Overrides(list)
    }

    /// CSV header of the results.
    pub fn header(&self) -> String {
        let mut cols = vec!["run".to_owned()];
        cols.extend(self.parameters.iter().map(|p| p.path.clone()));
        cols.extend(self.metric_names());
        cols.join(",")
    }

    /// The names of the compared patterns (`compare`): a preset's name, a
    /// file's stem; empty for other sweeps.
    pub fn labels(&self) -> Vec<String> {
        self.compare
            .iter()
            .flatten()
            .map(|p| {
                std::path::Path::new(p)
                    .file_stem()
                    .map_or_else(|| p.clone(), |s| s.to_string_lossy().into_owned())
            })
            .collect()
    }

    /// The metric columns of a row, after the run index and the parameters:
    /// [`METRICS`]; with `compare`, [`METRICS`] once per pattern
    /// (`proctolin.cycles`) and then [`PAIR_METRICS`].
    pub fn metric_names(&self) -> Vec<String> {
        let labels = self.labels();
        if labels.is_empty() {
            return METRICS.iter().map(|m| m.to_string()).collect();
        }
        let mut out: Vec<String> = labels
            .iter()
            .flat_map(|l| METRICS.iter().map(move |m| format!("{l}.{m}")))
            .collect();
        out.extend(PAIR_METRICS.iter().map(|m| m.to_string()));
        for c in &self.claim().criteria {
            out.push(format!("effect@{c:?}"));
            out.push(format!("holds@{c:?}"));
        }
        out
    }

    /// The claim of a paired sweep.
    pub fn claim(&self) -> Claim {
        self.claim.clone().unwrap_or_default()
    }

    /// This spec with every `factor` or `shift` range made a `range` about
    /// its value in `base` (so that the rows and the fingerprint carry the
    /// numbers run); `file` (the sweep) names a range it gives wrongly.
    pub fn resolved(&self, file: &str, base: &BaseConfigs) -> Result<SweepSpec, SweepError> {
        let mut out = self.clone();
        let values = base_values(self, base)?;
        for (p, &v) in out.parameters.iter_mut().zip(&values) {
            // The plan records a log scale, which a resolved range no longer implies.
            if p.scale() == Scale::Log {
                p.scale = Some(Scale::Log);
            }
            let (factor, shift) = (p.factor.take(), p.shift.take());
            if factor.is_none() && shift.is_none() {
                continue;
            }
            let [a, b] = match (factor, shift) {
                (Some(f), _) => f.map(|f| round12(v * f)),
                (_, Some(s)) => s.map(|s| round12(v + s)),
                _ => [v, v],
            };
            if !(a.is_finite() && b.is_finite() && a != b) {
                let file = base
                    .file(split(&p.path).0)
                    .map_or("sweep", |f| f.name.as_str());
                return Err(invalid(
                    file,
                    &p.path,
                    v,
                    "a `factor` or `shift` range needs a finite base value (a `factor` one that is not 0)",
                ).into());
            }
            p.range = Some([a.min(b), a.max(b)]);
            if p.scale() == Scale::Log && a.min(b) <= 0.0 {
                return Err(invalid(
                    file,
                    &p.path,
                    format!("[{}, {}]", a.min(b), a.max(b)),
                    "a log-scaled range needs both bounds > 0 (a `factor` of a negative base \
                     value: give `scale = \"linear\"`)",
                )
                .into());
            }
        }
        Ok(out)
    }
}

/// The chewing metrics a [`Claim`] can compare.
pub const CLAIM_METRICS: [&str; 5] = [
    "forward_excursion",
    "gap_open",
    "gap_closed",
    "closure_phase",
    "forward_while_closed",
];

impl SweepSpec {
    /// The number of runs, computed without building them (a float, so that
    /// an absurd design is counted, not overflowed).
    pub fn run_count(&self) -> f64 {
        match self.design {
            Design::Grid => self
                .parameters
                .iter()
                .map(|p| match (&p.values, p.steps) {
                    (Some(v), _) => v.len() as f64,
                    (None, Some(n)) => n as f64,
                    _ => 0.0,
                })
                .product(),
            Design::Lhs => self.samples.unwrap_or(0) as f64,
            Design::Sobol => self.samples.unwrap_or(0) as f64 * (self.parameters.len() + 2) as f64,
            Design::Morris => self.samples.unwrap_or(0) as f64 * (self.parameters.len() + 1) as f64,
        }
    }
}
