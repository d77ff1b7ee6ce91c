//! Building a [`MillModel`] from its files (model, geometry, muscles), with
//! every check a config must pass; its accessors.

use super::*;

impl MillModel {
    /// Loads a model from its file, and the settings its runs take from it
    /// ([`RunConfig`]); `resolve(key, name)` reads the file it names under
    /// `key` (`geometry` or `muscles`; the name is relative to the model
    /// file). Every error names the file and the key.
    pub fn load(
        model: &Source,
        resolve: impl Fn(&str, &str) -> Result<Source, ModelError>,
    ) -> Result<(Self, RunConfig), ModelError> {
        let cfg: ModelConfig = parse_toml(&model.name, &model.text)?;
        let geo_src = resolve("geometry", &cfg.geometry)?;
        let mus_src = resolve("muscles", &cfg.muscles)?;
        let geo: GeometryConfig = parse_toml(&geo_src.name, &geo_src.text)?;
        let skeleton = Skeleton::new(&geo).map_err(|source| ModelError::Geometry {
            file: geo_src.name.clone(),
            source,
        })?;
        let muscles_cfg: BTreeMap<String, HillParams> = parse_toml(&mus_src.name, &mus_src.text)?;
        let mill = Self::build(
            &cfg,
            &model.name,
            skeleton,
            &mus_src.name,
            &muscles_cfg,
            fnv1a(&[&model.text, &geo_src.text, &mus_src.text]),
        )?;
        Ok((mill, RunConfig::from_config(&cfg, &model.name)?))
    }

    fn build(
        cfg: &ModelConfig,
        file: &str,
        skeleton: Skeleton,
        muscles_file: &str,
        muscles_cfg: &BTreeMap<String, HillParams>,
        hash: u64,
    ) -> Result<Self, ModelError> {
        let rest = skeleton.lengths(skeleton.rest());
        MUSCLE_NAMES.check_keys(muscles_file, muscles_cfg.keys(), str::to_owned)?;
        let mut params = Vec::with_capacity(N_MUSCLES);
        let mut muscles = Vec::with_capacity(N_MUSCLES);
        for (i, name) in MUSCLES.iter().enumerate() {
            let p = muscles_cfg.get(*name).ok_or_else(|| {
                invalid(
                    muscles_file,
                    name,
                    "(missing)",
                    "every muscle needs a parameter set",
                )
            })?;
            let total = p.rest_fraction * p.l_c0 + p.series.rest_length;
            if !((total - rest[i]).abs() <= REST_LENGTH_TOLERANCE * rest[i]) {
                return Err(invalid(
                    muscles_file,
                    &format!("{name}.rest_fraction * {name}.l_c0 + {name}.series.rest_length"),
                    total,
                    &format!(
                        "must equal the path length at rest, {:?} mm (geometry): regenerate with `cargo xtask scale-muscles`",
                        rest[i]
                    ),
                ));
            }
            muscles.push(p.build().map_err(|source| ModelError::Muscle {
                file: format!("{muscles_file} [{name}]"),
                source,
            })?);
            params.push(*p);
        }
        let count = || invalid(muscles_file, "muscles", "", "wrong count");
        let muscles: [HillMuscle; N_MUSCLES] = muscles.try_into().map_err(|_| count())?;
        let muscle_params: [HillParams; N_MUSCLES] = params.try_into().map_err(|_| count())?;

        TISSUE_NAMES.check_keys(file, cfg.tissues.keys(), |k| format!("tissues.{k}"))?;
        let mut tissues = Vec::with_capacity(N_TISSUES);
        for (j, name) in TISSUES.iter().enumerate() {
            let t = cfg.tissues.get(*name).ok_or_else(|| {
                invalid(
                    file,
                    &format!("tissues.{name}"),
                    "(missing)",
                    "every tissue needs k1 and k2",
                )
            })?;
            let spring = SpringParams {
                rest_length: rest[N_MUSCLES + j],
                k1: t.k1,
                k2: t.k2,
            };
            tissues.push(
                spring
                    .build_tissue(&format!("tissues.{name}"))
                    .map_err(|source| ModelError::Muscle {
                        file: file.to_owned(),
                        source,
                    })?,
            );
        }
        let tissues: [ConnectiveTissue; N_TISSUES] = tissues
            .try_into()
            .map_err(|_| invalid(file, "tissues", "", "wrong count"))?;

        let mut innervation: [Option<Neuron>; N_MUSCLES] = [None; N_MUSCLES];
        for (neuron, targets) in &cfg.innervation {
            let key = format!("innervation.{neuron}");
            let ni = Neuron::ALL[NEURON_NAMES.index_of(file, &key, neuron)?];
            for m in targets {
                let mi = MUSCLE_NAMES.index_of(file, &key, m)?;
                if let Some(prev) = innervation[mi] {
                    return Err(invalid(
                        file,
                        &format!("innervation.{neuron}"),
                        m,
                        &format!("muscle already innervated by {}", prev.name()),
                    ));
                }
                innervation[mi] = Some(ni);
            }
        }
        let act_err = |source| ModelError::Activation {
            file: file.to_owned(),
            source,
        };
        MUSCLE_NAMES.check_keys(file, cfg.muscle_activation.keys(), |k| {
            format!("muscle_activation.{k}")
        })?;
        let activation_params: [ActivationParams; N_MUSCLES] = std::array::from_fn(|i| {
            cfg.muscle_activation
                .get(MUSCLES[i])
                .map_or(cfg.activation, |p| cfg.activation.patched(p))
        });
        let activation =
            build_activations(&activation_params, |i, source| ModelError::Activation {
                file: if cfg.muscle_activation.contains_key(MUSCLES[i]) {
                    format!("{file} [muscle_activation.{}]", MUSCLES[i])
                } else {
                    file.to_owned()
                },
                source,
            })?;
        cfg.drive.validate().map_err(act_err)?;
        let load = ExternalLoad::new(cfg.load).map_err(|source| ModelError::Geometry {
            file: file.to_owned(),
            source,
        })?;
        Ok(Self {
            skeleton,
            muscles,
            muscle_params,
            tissues,
            activation,
            activation_params,
            modulators: Vec::new(),
            drive: cfg.drive,
            innervation,
            load,
            hash,
        })
    }

    /// The skeleton.
    pub fn skeleton(&self) -> &Skeleton {
        &self.skeleton
    }

    /// The muscles, in [`MUSCLES`] order.
    pub fn muscles(&self) -> &[HillMuscle; N_MUSCLES] {
        &self.muscles
    }

    /// The muscle parameter sets, in [`MUSCLES`] order.
    pub fn muscle_params(&self) -> &[HillParams; N_MUSCLES] {
        &self.muscle_params
    }

    /// The neuromuscular transform of each muscle, in [`MUSCLES`] order.
    pub fn activations(&self) -> &[Activation; N_MUSCLES] {
        &self.activation
    }

    /// The parameters of each muscle's transform, in [`MUSCLES`] order.
    pub fn activation_params(&self) -> &[ActivationParams; N_MUSCLES] {
        &self.activation_params
    }

    /// This model with a modulator acting on its muscles: `action[i]` scales
    /// muscle `i`'s transform ([`Modulation`]). The hash changes with it.
    pub fn modulated(
        &self,
        name: &str,
        action: &[Modulation; N_MUSCLES],
    ) -> Result<Self, ModelError> {
        let params: [ActivationParams; N_MUSCLES] =
            std::array::from_fn(|i| self.activation_params[i].modulated(&action[i]));
        let activation = build_activations(&params, |i, source| ModelError::Activation {
            file: format!("{name} [muscles.{}]", MUSCLES[i]),
            source,
        })?;
        let text = format!("{action:?}");
        let mut modulators = self.modulators.clone();
        modulators.push(name.to_owned());
        Ok(Self {
            activation,
            activation_params: params,
            modulators,
            hash: fnv1a(&[&self.hash.to_string(), name, &text]),
            ..self.clone()
        })
    }

    /// The modulators acting on the muscles (their files), in order applied.
    pub fn modulators(&self) -> &[String] {
        &self.modulators
    }

    /// Spike-to-drive settings.
    pub fn drive_params(&self) -> &DriveParams {
        &self.drive
    }

    /// The lateral gap at rest, mm (twice the left cusp's distance from the midline).
    pub fn rest_gap(&self) -> f64 {
        2.0 * self.skeleton.cusps(self.skeleton.rest()).left.x
    }

    /// The external load.
    pub fn external_load(&self) -> &ExternalLoad {
        &self.load
    }

    /// Replaces the external load.
    pub fn with_load(mut self, load: ExternalLoad) -> Self {
        self.load = load;
        self
    }

    /// The motor neuron type driving each muscle.
    pub fn innervation(&self) -> &[Option<Neuron>; N_MUSCLES] {
        &self.innervation
    }

    /// FNV-1a hash of the model, geometry and muscle texts.
    pub fn hash(&self) -> u64 {
        self.hash
    }
}

/// Builds every muscle's transform; `err(i, e)` names the failing one.
fn build_activations(
    params: &[ActivationParams; N_MUSCLES],
    err: impl Fn(usize, activation::ActivationError) -> ModelError,
) -> Result<[Activation; N_MUSCLES], ModelError> {
    let mut out = [params[0].build().map_err(|e| err(0, e))?; N_MUSCLES];
    for (i, p) in params.iter().enumerate().skip(1) {
        out[i] = p.build().map_err(|e| err(i, e))?;
    }
    Ok(out)
}
