//! Loading a scenario and validating it once, section by section.

use super::*;

impl Scenario {
    /// Parses a scenario from TOML text and validates it.
    ///
    /// Missing keys take their defaults (the empty string is [`Scenario::default`]);
    /// unknown keys and wrong types are [`ConfigError::Parse`] naming the key by its dotted
    /// path, what it takes and the line; a syntax error keeps toml's message, which shows the
    /// line.
    pub fn from_toml_str(s: &str) -> Result<Scenario, ConfigError> {
        let scenario: Scenario = toml::from_str(s).map_err(|e| ConfigError::Parse {
            message: explain(s, &e),
        })?;
        scenario.validate()?;
        Ok(scenario)
    }

    /// Reads, parses and validates a scenario file.
    ///
    /// A parse error's message is prefixed with the path.
    pub fn load(path: &Path) -> Result<Scenario, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Scenario::from_toml_str(&text).map_err(|e| match e {
            ConfigError::Parse { message } => ConfigError::Parse {
                message: format!("{}: {message}", path.display()),
            },
            other => other,
        })
    }

    /// Checks every value; returns the first problem in this fixed order: `name`,
    /// `vehicle` (thrust, Isp, burnout mass > 0), `initial` (field order), burnout mass
    /// below `initial.m_kg`, `target` (reference conditions, reference state, explicit
    /// target), `guidance` (field order, with `tolerances` and `initial_guess` in place),
    /// `qp`, `actuator`, `plant`, `perturbation`.
    ///
    /// Of `target.reference_state`, only the fields of the listed reference conditions are
    /// range-checked (the others, mass included, need only be finite); `initial` and an
    /// explicit `target.target` are range-checked in full.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.validate_name()?;
        self.validate_vehicle_and_initial()?;
        self.validate_target()?;
        self.validate_guidance_conditions()?;
        self.validate_guidance_tolerances_and_guess()?;
        self.validate_guidance_steps()?;
        self.validate_qp()?;
        self.validate_actuator()?;
        self.validate_plant()?;
        self.validate_perturbation()
    }

    /// `name`: 1 to 64 characters.
    fn validate_name(&self) -> Result<(), ConfigError> {
        let chars = self.name.chars().count();
        if !(1..=64).contains(&chars) {
            return Err(ConfigError::OutOfRange {
                field: "name".to_string(),
                allowed: "1 to 64 characters".to_string(),
                got: format!("{chars} characters"),
            });
        }
        Ok(())
    }

    /// `vehicle` (thrust, Isp, burnout mass > 0), `initial` (field order), and the burnout
    /// mass below `initial.m_kg`.
    fn validate_vehicle_and_initial(&self) -> Result<(), ConfigError> {
        let v = &self.vehicle;
        real("vehicle.thrust_n", v.thrust_n, Excluded(0.0), Included(1e8))?;
        real("vehicle.isp_s", v.isp_s, Excluded(0.0), Included(1000.0))?;
        real(
            "vehicle.burnout_mass_kg",
            v.burnout_mass_kg,
            Excluded(0.0),
            Unbounded,
        )?;

        state("initial", &self.initial, |_| true)?;
        if v.burnout_mass_kg >= self.initial.m_kg {
            return Err(ConfigError::OutOfRange {
                field: "vehicle.burnout_mass_kg".to_string(),
                allowed: format!("(0, {}) (below initial.m_kg)", fmt_num(self.initial.m_kg)),
                got: fmt_num(v.burnout_mass_kg),
            });
        }
        Ok(())
    }

    /// `target`: reference conditions, reference state (only the listed conditions
    /// range-checked), explicit target (required when no reference is computed).
    fn validate_target(&self) -> Result<(), ConfigError> {
        let t = &self.target;
        let reference = &t.reference_conditions;
        conditions("target.reference_conditions", reference, true)?;
        state("target.reference_state", &t.reference_state, |c| {
            c.is_some_and(|c| reference.contains(&c))
        })?;
        match &t.target {
            Some(target) => state("target.target", target, |_| true)?,
            None if !t.compute_reference => {
                return Err(ConfigError::Missing {
                    field: "target.target".to_string(),
                    reason: "when target.compute_reference = false".to_string(),
                });
            }
            None => {}
        }
        Ok(())
    }

    /// `guidance` from `nodes` to `dtf_weight`: grid, period, the condition sets (no overlap)
    /// and the secondary pursuit.
    fn validate_guidance_conditions(&self) -> Result<(), ConfigError> {
        let g = &self.guidance;
        int_range("guidance.nodes", g.nodes as u64, ranges::NODES)?;
        int_range(
            "guidance.period_ticks",
            g.period_ticks.into(),
            ranges::PERIOD_TICKS,
        )?;
        conditions("guidance.primary", &g.primary, true)?;
        conditions("guidance.secondary", &g.secondary, false)?;
        if let Some(c) = g.primary.iter().find(|c| g.secondary.contains(c)) {
            return Err(ConfigError::ConditionOverlap {
                name: c.name().to_string(),
            });
        }
        real(
            "guidance.secondary_weight",
            g.secondary_weight,
            Included(0.0),
            Unbounded,
        )?;
        real(
            "guidance.secondary_step_deg",
            g.secondary_step_deg,
            Excluded(0.0),
            Included(180.0),
        )?;
        real(
            "guidance.secondary_stop_s",
            g.secondary_stop_s,
            Included(0.0),
            Unbounded,
        )?;
        real(
            "guidance.secondary_drift",
            g.secondary_drift,
            Included(1.0),
            Included(100.0),
        )?;
        real(
            "guidance.dtf_weight",
            g.dtf_weight,
            Excluded(0.0),
            Unbounded,
        )?;
        Ok(())
    }

    /// `guidance.tolerances` (each > 0) and a constant `guidance.initial_guess`.
    fn validate_guidance_tolerances_and_guess(&self) -> Result<(), ConfigError> {
        let g = &self.guidance;
        for (key, value) in g.tolerances.terminal_fields() {
            real(
                &format!("guidance.tolerances.{key}"),
                value,
                Excluded(0.0),
                Unbounded,
            )?;
        }
        if let InitialGuess::Constant {
            alpha_deg,
            beta_deg,
            tf_s,
        } = g.initial_guess
        {
            let p = "guidance.initial_guess";
            real(
                &format!("{p}.alpha_deg"),
                alpha_deg,
                Included(-90.0),
                Included(90.0),
            )?;
            real(
                &format!("{p}.beta_deg"),
                beta_deg,
                Included(-90.0),
                Included(90.0),
            )?;
            real(
                &format!("{p}.tf_s"),
                tf_s,
                Excluded(0.0),
                Included(10_000.0),
            )?;
        }
        Ok(())
    }

    /// `guidance` from `coast_s` on: coast, step caps and corrections per cycle.
    fn validate_guidance_steps(&self) -> Result<(), ConfigError> {
        let g = &self.guidance;
        real("guidance.coast_s", g.coast_s, Included(0.0), Unbounded)?;
        real(
            "guidance.max_step_deg",
            g.max_step_deg,
            Excluded(0.0),
            Included(180.0),
        )?;
        real("guidance.max_dtf_s", g.max_dtf_s, Excluded(0.0), Unbounded)?;
        int_range(
            "guidance.max_corrections_per_cycle",
            g.max_corrections_per_cycle.into(),
            IntRange::new(1, 20),
        )?;
        real(
            "guidance.secondary_corrections_per_s",
            g.secondary_corrections_per_s,
            Excluded(0.0),
            Included(10_000.0),
        )?;
        Ok(())
    }

    /// `qp`: dtf bound, slack weight, time limit, iteration limit.
    fn validate_qp(&self) -> Result<(), ConfigError> {
        let q = &self.qp;
        for (field, v, hi) in [
            ("qp.dtf_max_s", q.dtf_max_s, Unbounded),
            ("qp.slack_weight", q.slack_weight, Unbounded),
            ("qp.time_limit_s", q.time_limit_s, Included(10.0)),
        ] {
            real(field, v, Excluded(0.0), hi)?;
        }
        int_range("qp.max_iter", q.max_iter.into(), IntRange::new(1, 10_000))?;
        Ok(())
    }

    /// `actuator`: angle bounds and rate.
    fn validate_actuator(&self) -> Result<(), ConfigError> {
        let a = &self.actuator;
        angle_bounds("actuator.alpha", a.alpha_min_deg, a.alpha_max_deg)?;
        angle_bounds("actuator.beta", a.beta_min_deg, a.beta_max_deg)?;
        real(
            "actuator.rate_max_dps",
            a.rate_max_dps,
            Excluded(0.0),
            Unbounded,
        )?;
        let initial = [
            (
                "alpha",
                a.initial_alpha_deg,
                a.alpha_min_deg,
                a.alpha_max_deg,
            ),
            ("beta", a.initial_beta_deg, a.beta_min_deg, a.beta_max_deg),
        ];
        for (axis, v, lo, hi) in initial {
            if let Some(v) = v {
                let field = format!("actuator.initial_{axis}_deg");
                finite(&field, v)?;
                if !(lo..=hi).contains(&v) {
                    return Err(ConfigError::OutOfRange {
                        field,
                        allowed: format!(
                            "[{lo}, {hi}] (actuator.{axis}_min_deg to actuator.{axis}_max_deg)"
                        ),
                        got: v.to_string(),
                    });
                }
            }
        }
        if a.initial_alpha_deg.is_some() != a.initial_beta_deg.is_some() {
            let missing = if a.initial_alpha_deg.is_some() {
                "actuator.initial_beta_deg"
            } else {
                "actuator.initial_alpha_deg"
            };
            return Err(ConfigError::Missing {
                field: missing.to_string(),
                reason: "when the other initial deflection is given (both or neither)".to_string(),
            });
        }
        Ok(())
    }

    /// `plant`: rate, and a deadline within the guidance period.
    fn validate_plant(&self) -> Result<(), ConfigError> {
        let g = &self.guidance;
        let p = &self.plant;
        int_range("plant.rate_hz", p.rate_hz.into(), ranges::RATE_HZ)?;
        if !(1..=g.period_ticks).contains(&p.deadline_ticks) {
            return Err(ConfigError::OutOfRange {
                field: "plant.deadline_ticks".to_string(),
                allowed: format!(
                    "integer in [1, {}] (at most guidance.period_ticks)",
                    g.period_ticks
                ),
                got: p.deadline_ticks.to_string(),
            });
        }
        Ok(())
    }

    /// `perturbation`: thrust scale, faults and their start times.
    fn validate_perturbation(&self) -> Result<(), ConfigError> {
        let f = &self.perturbation;
        real_range("perturbation.kT", f.k_t, ranges::K_T)?;
        real_range("perturbation.kT_start_s", f.k_t_start_s, ranges::START_S)?;
        fault("perturbation.alpha_fault", &f.alpha_fault)?;
        fault("perturbation.beta_fault", &f.beta_fault)?;
        real_range(
            "perturbation.fault_start_s",
            f.fault_start_s,
            ranges::START_S,
        )?;
        Ok(())
    }

    /// The scenario as TOML that [`Scenario::from_toml_str`] reads back to an equal value
    /// (an absent `target.target` is left out).
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).expect("every scenario value has a TOML form")
    }

    /// The primary conditions, in file order.
    pub fn primary(&self) -> &[Condition] {
        &self.guidance.primary
    }

    /// The secondary conditions, in file order.
    pub fn secondary(&self) -> &[Condition] {
        &self.guidance.secondary
    }

    /// The guidance period, s: `guidance.period_ticks` plant ticks.
    pub fn guidance_period_s(&self) -> f64 {
        f64::from(self.guidance.period_ticks) / f64::from(self.plant.rate_hz)
    }

    /// The conditions the nominal reference must meet, in file order.
    pub fn reference_conditions(&self) -> &[Condition] {
        &self.target.reference_conditions
    }
}
