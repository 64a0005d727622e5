use super::*;

/// The variant's name (exhaustive, so a new variant must be named here).
fn kind(e: &ConfigError) -> &'static str {
    match e {
        ConfigError::OutOfRange { .. } => "OutOfRange",
        ConfigError::NotFinite { .. } => "NotFinite",
        ConfigError::InvertedBounds { .. } => "InvertedBounds",
        ConfigError::DuplicateCondition { .. } => "DuplicateCondition",
        ConfigError::EmptyConditions { .. } => "EmptyConditions",
        ConfigError::ConditionOverlap { .. } => "ConditionOverlap",
        ConfigError::Missing { .. } => "Missing",
        ConfigError::Parse { .. } => "Parse",
        ConfigError::Io { .. } => "Io",
    }
}

/// A full `[header]` state table with the initial state's values, `key` set to `value`
/// (or added, if not a state key).
fn state_table(header: &str, key: &str, value: &str) -> String {
    let initial = toml::to_string(&Scenario::default().initial).unwrap();
    let mut out = format!("[{header}]\n");
    for line in initial.lines() {
        if line.split(" = ").next() == Some(key) {
            out += &format!("{key} = {value}\n");
        } else {
            out += &format!("{line}\n");
        }
    }
    if !out.contains(&format!("\n{key} = ")) {
        out += &format!("{key} = {value}\n");
    }
    out
}

/// Bad scenario texts, one a line: `TOML | expected variant | text the message must
/// contain` (the dotted field for validation errors, the key for toml's parse errors),
/// `\n` standing for a line break of the TOML.
const BAD_INPUTS: &str = r#"
[guidance]\nnodes = 1 | OutOfRange | guidance.nodes
[guidance]\nnodes = 65 | OutOfRange | guidance.nodes
[guidance]\nnodes = -3 | Parse | nodes
[guidance]\nnodes = "ten" | Parse | nodes
[guidance]\nperiod_ticks = 0 | OutOfRange | guidance.period_ticks
[vehicle]\nthrust_n = -1 | OutOfRange | vehicle.thrust_n
[vehicle]\nthrust_n = nan | NotFinite | vehicle.thrust_n
[vehicle]\nisp_s = inf | NotFinite | vehicle.isp_s
[vehicle]\nisp_s = 1001 | OutOfRange | vehicle.isp_s
[vehicle]\nburnout_mass_kg = 20000.0 | OutOfRange | vehicle.burnout_mass_kg
name = "" | OutOfRange | name
[target]\nreference_conditions = [] | EmptyConditions | target.reference_conditions
[target]\nreference_conditions = ["h", "altitude"] | Parse | target.reference_conditions
[target]\ncompute_reference = false | Missing | target.target
[guidance]\nprimary = ["h", "alt"] | Parse | guidance.primary
[guidance]\nprimary = [] | EmptyConditions | guidance.primary
[guidance]\nsecondary = ["lon", "lon"] | DuplicateCondition | guidance.secondary
[guidance]\nprimary = ["h", "lon"] | ConditionOverlap | guidance.secondary
[guidance]\nsecondary_weight = -1.0 | OutOfRange | guidance.secondary_weight
[guidance]\ndtf_weight = 0.0 | OutOfRange | guidance.dtf_weight
[guidance.tolerances]\nv_mps = 0.0 | OutOfRange | guidance.tolerances.v_mps
[guidance.initial_guess]\nkind = "constant"\nalpha_deg = 91.0\nbeta_deg = 0.0\ntf_s = 300.0 | OutOfRange | guidance.initial_guess.alpha_deg
[guidance.initial_guess]\nkind = "constant"\nalpha_deg = 0.0\nbeta_deg = 0.0\ntf_s = 0.0 | OutOfRange | guidance.initial_guess.tf_s
[guidance]\nmax_step_deg = 180.5 | OutOfRange | guidance.max_step_deg
[guidance]\nmax_corrections_per_cycle = 21 | OutOfRange | guidance.max_corrections_per_cycle
[guidance]\nsecondary_corrections_per_s = 0.0 | OutOfRange | guidance.secondary_corrections_per_s
[guidance]\nmode = "nonlinear" | Parse | nonlinear
[qp]\ntime_limit_s = 11.0 | OutOfRange | qp.time_limit_s
[qp]\nmax_iter = 0 | OutOfRange | qp.max_iter
[qp]\nslack_weight = 0.0 | OutOfRange | qp.slack_weight
[actuator]\nalpha_min_deg = 30.0\nalpha_max_deg = -30.0 | InvertedBounds | actuator.alpha_min_deg
[actuator]\nbeta_min_deg = 10.0\nbeta_max_deg = 10.0 | InvertedBounds | actuator.beta_min_deg
[actuator]\nbeta_max_deg = 95.0 | OutOfRange | actuator.beta_max_deg
[actuator]\nrate_max_dps = 0.0 | OutOfRange | actuator.rate_max_dps
[actuator]\ninitial_alpha_deg = 60.5\ninitial_beta_deg = 0.0 | OutOfRange | actuator.initial_alpha_deg
[actuator]\nbeta_max_deg = 10.0\ninitial_alpha_deg = 0.0\ninitial_beta_deg = 12.0 | OutOfRange | actuator.initial_beta_deg
[actuator]\ninitial_alpha_deg = 3.0 | Missing | actuator.initial_beta_deg
[actuator]\ninitial_alpha_deg = nan\ninitial_beta_deg = 0.0 | NotFinite | actuator.initial_alpha_deg
[plant]\nrate_hz = 0 | OutOfRange | plant.rate_hz
[plant]\ndeadline_ticks = 11 | OutOfRange | plant.deadline_ticks
[plant]\ndeadline_ticks = 0 | OutOfRange | plant.deadline_ticks
[perturbation]\nkT = 0.0 | OutOfRange | perturbation.kT
[perturbation]\nkT = 3.5 | OutOfRange | perturbation.kT
[perturbation]\nkT_start_s = -1.0 | OutOfRange | perturbation.kT_start_s
[perturbation]\nfault_start_s = -0.5 | OutOfRange | perturbation.fault_start_s
[perturbation.beta_fault]\nkind = "loe"\nkc = 3.5 | OutOfRange | perturbation.beta_fault.kc
[perturbation.alpha_fault]\nkind = "stuck" | Parse | stuck
[perturbation]\nk_t = 0.9 | Parse | k_t
foo = 1 | Parse | foo
[guidance]\nnodez = 10 | Parse | nodez
[guidanse]\nnodes = 10 | Parse | guidanse
[guidance\nnodes = 10 | Parse | line 1
name = "unterminated | Parse | line 1
[vehicle]\nthrust_n = 1.0\nthrust_n = 2.0 | Parse | thrust_n
"#;

/// Bad values in a full state table, one a line: `table | key | value | expected
/// variant | text the message must contain`.
const BAD_STATE_KEYS: &str = r#"
initial | lat_deg | 89.0 | OutOfRange | initial.lat_deg
initial | lat_deg | -89.0 | OutOfRange | initial.lat_deg
initial | v_mps | 0.0 | OutOfRange | initial.v_mps
initial | h_m | -1.0 | OutOfRange | initial.h_m
initial | gamma_deg | 90.5 | OutOfRange | initial.gamma_deg
initial | chi_deg | -180.5 | OutOfRange | initial.chi_deg
initial | m_kg | 0.0 | OutOfRange | initial.m_kg
initial | lon_deg | -nan | NotFinite | initial.lon_deg
initial | bogus | 1.0 | Parse | bogus
target.reference_state | v_mps | 0.0 | OutOfRange | target.reference_state.v_mps
target.reference_state | m_kg | nan | NotFinite | target.reference_state.m_kg
target.target | lat_deg | 95.0 | OutOfRange | target.target.lat_deg
"#;

/// The non-empty lines of a ` | `-separated table, split into their cells.
fn table(text: &'static str) -> Vec<Vec<&'static str>> {
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split(" | ").collect())
        .collect()
}

/// Bad inputs: (TOML, expected variant, text the message must contain: the dotted
/// field for validation errors, the key for toml's parse errors).
fn bad_inputs() -> Vec<(String, &'static str, &'static str)> {
    let fixed = table(BAD_INPUTS);
    let mut all: Vec<(String, &str, &str)> = fixed
        .iter()
        .map(|r| (r[0].replace("\\n", "\n"), r[1], r[2]))
        .collect();
    let states = table(BAD_STATE_KEYS);
    for r in &states {
        all.push((state_table(r[0], r[1], r[2]), r[3], r[4]));
    }
    // A key of another kind than the chosen one, or a key the chosen kind needs, named
    // by its dotted path (these are parse errors: toml's message carries the line).
    for (kind, key) in [
        ("none", "kc"),
        ("float", "kc"),
        ("lock_in_place", "kc"),
        ("hard_over_max", "kc"),
        ("hard_over_min", "kc"),
    ] {
        for axis in ["alpha_fault", "beta_fault"] {
            all.push((
                format!("[perturbation.{axis}]\nkind = \"{kind}\"\n{key} = 0.5"),
                "Parse",
                if axis == "alpha_fault" {
                    "perturbation.alpha_fault.kc does not apply"
                } else {
                    "perturbation.beta_fault.kc does not apply"
                },
            ));
        }
    }
    for (key, needle) in [
        (
            "alpha_deg",
            "guidance.initial_guess.alpha_deg does not apply",
        ),
        ("beta_deg", "guidance.initial_guess.beta_deg does not apply"),
        ("tf_s", "guidance.initial_guess.tf_s does not apply"),
    ] {
        all.push((
            format!("[guidance.initial_guess]\nkind = \"reference\"\n{key} = 1.0"),
            "Parse",
            needle,
        ));
        // With kind left out, the default kind "reference" applies.
        all.push((
            format!("[guidance.initial_guess]\n{key} = 1.0"),
            "Parse",
            needle,
        ));
    }
    all.push((
        "[perturbation.alpha_fault]\nkc = 0.5".to_string(),
        "Parse",
        "perturbation.alpha_fault.kc does not apply to kind \"none\", the default",
    ));
    all.push((
        "[perturbation.alpha_fault]\nkind = \"loe\"".to_string(),
        "Parse",
        "perturbation.alpha_fault.kc is required when kind = \"loe\"",
    ));
    all.push((
        "[guidance.initial_guess]\nkind = \"constant\"\nalpha_deg = 1.0".to_string(),
        "Parse",
        "guidance.initial_guess.tf_s is required when kind = \"constant\"",
    ));
    all.push((
        "[perturbation.beta_fault]\nkind = \"loe\"\nkcc = 0.5".to_string(),
        "Parse",
        "kcc",
    ));
    all.push((
        "[guidance.initial_guess]\nkind = \"constant\"\ntf_s = 50.0\ngamma_deg = 1.0".to_string(),
        "Parse",
        "gamma_deg",
    ));
    all
}

#[test]
fn scenario_bad_inputs_are_rejected_with_the_field_named() {
    let bad = bad_inputs();
    for (input, want, needle) in &bad {
        let (want, needle) = (*want, *needle);
        let err = match Scenario::from_toml_str(input) {
            Ok(_) => panic!("accepted bad input:\n{input}"),
            Err(e) => e,
        };
        let message = err.to_string();
        assert_eq!(kind(&err), want, "input:\n{input}\nerror: {message}");
        assert!(
            message.contains(needle),
            "message lacks `{needle}`; input:\n{input}\nerror: {message}"
        );
        match &err {
            ConfigError::Parse { .. } | ConfigError::ConditionOverlap { .. } => {}
            _ => assert_eq!(err.field(), Some(needle), "input:\n{input}"),
        }
    }
    assert!(bad.len() >= 15);
}

#[test]
fn scenario_error_messages_name_the_allowed_range() {
    let e = Scenario::from_toml_str("[guidance]\nnodes = 1").unwrap_err();
    assert_eq!(
        e,
        ConfigError::OutOfRange {
            field: "guidance.nodes".into(),
            allowed: "integer in [2, 64]".into(),
            got: "1".into(),
        }
    );
    let e = Scenario::from_toml_str("[vehicle]\nthrust_n = -1").unwrap_err();
    assert_eq!(
        e.to_string(),
        "vehicle.thrust_n = -1 is out of range: allowed (0, 1e8]"
    );
    let e = Scenario::from_toml_str("[guidance]\ncoast_s = -1").unwrap_err();
    assert!(e.to_string().ends_with("allowed >= 0"), "{e}");
    let e =
        Scenario::from_toml_str("[actuator]\nalpha_min_deg = 30\nalpha_max_deg = -30").unwrap_err();
    assert_eq!(
        e,
        ConfigError::InvertedBounds {
            field: "actuator.alpha_min_deg".into(),
            low: 30.0,
            high: -30.0,
        }
    );
    let e = Scenario::from_toml_str("[guidance]\nprimary = [\"h\", \"lon\"]").unwrap_err();
    assert_eq!(e, ConfigError::ConditionOverlap { name: "lon".into() });
    assert!(e.to_string().contains("guidance.primary"));
    let e = Scenario::from_toml_str("[guidance]\nprimary = [\"x\"]").unwrap_err();
    assert!(e.to_string().contains("h, lon, lat, V, gamma, chi"), "{e}");
    let e = Scenario::from_toml_str("[plant]\ndeadline_ticks = 11").unwrap_err();
    assert!(e.to_string().contains("guidance.period_ticks"), "{e}");
    // A parse error keeps toml's message with the line.
    let e = Scenario::from_toml_str("name = \"x\"\n[guidance]\nnodez = 10").unwrap_err();
    let m = e.to_string();
    assert!(m.contains("line 3") && m.contains("nodez"), "{m}");
}

#[test]
fn scenario_first_problem_in_fixed_order_is_reported() {
    let e = Scenario::from_toml_str("[plant]\nrate_hz = 0\n[guidance]\nnodes = 1").unwrap_err();
    assert_eq!(e.field(), Some("guidance.nodes"));
    let e = Scenario::from_toml_str("name = \"\"\n[vehicle]\nthrust_n = nan").unwrap_err();
    assert_eq!(e.field(), Some("name"));
}

#[test]
fn scenario_empty_string_is_the_default_and_valid() {
    let s = Scenario::from_toml_str("").unwrap();
    assert_eq!(s, Scenario::default());
    Scenario::default().validate().unwrap();
    assert_eq!(
        s.primary(),
        [
            Condition::H,
            Condition::Lat,
            Condition::V,
            Condition::Gamma,
            Condition::Chi
        ]
    );
    assert_eq!(s.secondary(), [Condition::Lon]);
    assert_eq!(s.reference_conditions(), s.primary());
}

#[test]
fn scenario_default_round_trips_through_toml() {
    let d = Scenario::default();
    let text = d.to_toml_string();
    assert_eq!(Scenario::from_toml_str(&text).unwrap(), d, "{text}");
}

/// A scenario with every section and non-default values everywhere.
const FULL: &str = r#"
name = "full"

[vehicle]
thrust_n = 440000.0
isp_s = 310.0
burnout_mass_kg = 6000.0

[initial]
h_m = 120000.0
lon_deg = 0.5
lat_deg = 2.0
v_mps = 5400.0
gamma_deg = 9.0
chi_deg = 0.1
m_kg = 17000.0

[target]
compute_reference = false
reference_conditions = ["h", "V", "gamma"]

[target.reference_state]
h_m = 140000.0
lon_deg = 999.0
lat_deg = 2.0
v_mps = 6700.0
gamma_deg = 3.0
chi_deg = 0.0
m_kg = 11000.0

[target.target]
h_m = 144000.0
lon_deg = 1.9858
lat_deg = 2.0379
v_mps = 6733.0
gamma_deg = 3.3968
chi_deg = -0.107
m_kg = 10900.0

[guidance]
nodes = 16
period_ticks = 20
mode = "qp"
primary = ["h", "V", "gamma"]
secondary = ["lat", "chi"]
secondary_weight = 0.0
free_final_time = false
effort = "correction"
dtf_weight = 1.0
coast_s = 0.0
max_step_deg = 180.0
max_dtf_s = 5.0
max_corrections_per_cycle = 3
estimate_thrust = false
estimate_effectiveness = true

[guidance.tolerances]
h_m = 2.0
lon_deg = 1e-4
lat_deg = 1e-4
v_mps = 0.1
gamma_deg = 1e-3
chi_deg = 1e-3

[guidance.initial_guess]
kind = "constant"
alpha_deg = 0.0
beta_deg = -5.0
tf_s = 250.0

[qp]
dtf_max_s = 3.0
slack_weight = 1e4
time_limit_s = 10.0
max_iter = 10000

[actuator]
alpha_min_deg = -90.0
alpha_max_deg = 90.0
beta_min_deg = -10.0
beta_max_deg = 20.0
rate_max_dps = 5.0
initial_alpha_deg = -30.0
initial_beta_deg = 5.0

[plant]
rate_hz = 10000
deadline_ticks = 20

[perturbation]
kT = 3.0
kT_start_s = 10.0
fault_start_s = 20.0

[perturbation.alpha_fault]
kind = "loe"
kc = 0.0

[perturbation.beta_fault]
kind = "hard_over_min"
"#;

#[test]
fn scenario_full_example_parses() {
    let s = Scenario::from_toml_str(FULL).unwrap();
    assert_eq!(s.name, "full");
    assert_eq!(s.vehicle.burnout_mass_kg, 6000.0);
    assert!(!s.target.compute_reference);
    assert_eq!(s.target.target.unwrap().m_kg, 10_900.0);
    // Longitude is not a reference condition here, so its value is not range-checked.
    assert_eq!(s.target.reference_state.lon_deg, 999.0);
    assert_eq!(s.guidance.nodes, 16);
    assert_eq!(s.guidance.mode, GuidanceMode::Qp);
    assert_eq!(s.guidance.effort, Effort::Correction);
    assert_eq!(s.guidance.tolerances.v_mps, 0.1);
    assert_eq!(
        s.guidance.initial_guess,
        InitialGuess::Constant {
            alpha_deg: 0.0,
            beta_deg: -5.0,
            tf_s: 250.0
        }
    );
    assert_eq!(s.qp.max_iter, 10_000);
    assert_eq!(s.actuator.beta_max_deg, 20.0);
    let u0 = s.actuator.initial_deflection().unwrap();
    assert_eq!(u0[0], (-30.0_f64).to_radians());
    assert_eq!(u0[1], 5.0_f64.to_radians());
    assert_eq!(Scenario::default().actuator.initial_deflection(), None);
    assert_eq!(s.plant.deadline_ticks, 20);
    assert_eq!(s.perturbation.k_t, 3.0);
    assert_eq!(s.perturbation.alpha_fault, ActuatorFault::Loe { kc: 0.0 });
    assert_eq!(s.perturbation.beta_fault, ActuatorFault::HardOverMin);
    assert_eq!(s.primary(), [Condition::H, Condition::V, Condition::Gamma]);
    assert_eq!(s.secondary(), [Condition::Lat, Condition::Chi]);
    assert_eq!(
        s.reference_conditions(),
        [Condition::H, Condition::V, Condition::Gamma]
    );
    // It round-trips too, with the explicit target and tagged enums.
    assert_eq!(Scenario::from_toml_str(&s.to_toml_string()).unwrap(), s);
}

#[test]
fn scenario_kt_090_example_file_parses() {
    let s = Scenario::from_toml_str(include_str!("../../../scenarios/kT-0.90.toml")).unwrap();
    // The file writes out every default; only the name and kT differ.
    let expected = Scenario {
        name: "kT-0.90".to_string(),
        perturbation: PerturbationConfig {
            k_t: 0.90,
            ..PerturbationConfig::default()
        },
        ..Scenario::default()
    };
    assert_eq!(s, expected);
}

#[test]
fn scenario_load_reads_a_file_and_reports_io_errors() {
    let dir = std::env::temp_dir().join(format!("scenario-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let good = dir.join("good.toml");
    std::fs::write(&good, "name = \"file\"\n[plant]\nrate_hz = 50\n").unwrap();
    let s = Scenario::load(&good).unwrap();
    assert_eq!(s.name, "file");
    assert_eq!(s.plant.rate_hz, 50);

    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "bogus = 1\n").unwrap();
    let e = Scenario::load(&bad).unwrap_err();
    assert_eq!(kind(&e), "Parse");
    assert!(e.to_string().contains("bad.toml") && e.to_string().contains("bogus"));

    let missing = dir.join("missing.toml");
    let e = Scenario::load(&missing).unwrap_err();
    assert_eq!(kind(&e), "Io");
    assert!(e.to_string().contains("missing.toml"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Reads one key of a state.
type Read = fn(&StateDeg) -> f64;

/// The seven keys of a state table, with a way to read each.
const STATE_KEYS: [(&str, Read); 7] = [
    ("h_m", |s| s.h_m),
    ("lon_deg", |s| s.lon_deg),
    ("lat_deg", |s| s.lat_deg),
    ("v_mps", |s| s.v_mps),
    ("gamma_deg", |s| s.gamma_deg),
    ("chi_deg", |s| s.chi_deg),
    ("m_kg", |s| s.m_kg),
];

/// Writes each key of a state table alone into `[header]` (with `prefix` before it) and
/// checks, through `pick`, that it has the value written and every other key its
/// `nominal` value.
fn check_partial_state(
    prefix: &str,
    header: &str,
    nominal: StateDeg,
    pick: fn(&Scenario) -> StateDeg,
) {
    for (i, (key, _)) in STATE_KEYS.iter().enumerate() {
        // A value differing from the nominal one and valid for every key.
        let value = 1.25;
        let text = format!("{prefix}[{header}]\n{key} = {value}\n");
        let s = Scenario::from_toml_str(&text).unwrap_or_else(|e| panic!("{text}\n{e}"));
        let got = pick(&s);
        for (j, (other, read)) in STATE_KEYS.iter().enumerate() {
            let want = if i == j { value } else { read(&nominal) };
            assert_eq!(read(&got), want, "{header}.{other} with only {key} given");
        }
    }
}

#[test]
fn scenario_state_tables_take_each_left_out_key_from_the_nominal_state() {
    // The burnout mass must stay below the initial mass, so give a small one.
    check_partial_state(
        "[vehicle]\nburnout_mass_kg = 1.0\n",
        "initial",
        NOMINAL_INITIAL,
        |s| s.initial,
    );
    check_partial_state("", "target.reference_state", NOMINAL_TARGET, |s| {
        s.target.reference_state
    });
    check_partial_state(
        "[target]\ncompute_reference = false\n",
        "target.target",
        NOMINAL_TARGET,
        |s| s.target.target.expect("explicit target given"),
    );
    // One key given: only the altitude.
    let s = Scenario::from_toml_str("[initial]\nh_m = 120000.0").unwrap();
    assert_eq!(
        s.initial,
        StateDeg {
            h_m: 120_000.0,
            ..NOMINAL_INITIAL
        }
    );
    // An empty state table is the nominal state.
    let s = Scenario::from_toml_str("[initial]\n[target.reference_state]\n").unwrap();
    assert_eq!(s, Scenario::default());
    // A value left in is still range-checked.
    let e = Scenario::from_toml_str("[initial]\nlat_deg = 95.0").unwrap_err();
    assert_eq!(e.field(), Some("initial.lat_deg"));
}

#[test]
fn scenario_tagged_tables_take_their_own_keys_with_defaults() {
    let guess = |text: &str| {
        Scenario::from_toml_str(text)
            .unwrap_or_else(|e| panic!("{text}\n{e}"))
            .guidance
            .initial_guess
    };
    assert_eq!(
        guess("[guidance.initial_guess]\nkind = \"constant\"\nalpha_deg = 5.0\ntf_s = 45.0"),
        InitialGuess::Constant {
            alpha_deg: 5.0,
            beta_deg: 0.0,
            tf_s: 45.0
        }
    );
    assert_eq!(
        guess("[guidance.initial_guess]\nkind = \"constant\"\nbeta_deg = -2.0\ntf_s = 45.0"),
        InitialGuess::Constant {
            alpha_deg: 0.0,
            beta_deg: -2.0,
            tf_s: 45.0
        }
    );
    assert_eq!(
        guess("[guidance.initial_guess]\nkind = \"constant\"\ntf_s = 45.0"),
        InitialGuess::Constant {
            alpha_deg: 0.0,
            beta_deg: 0.0,
            tf_s: 45.0
        }
    );
    // kind left out: the default kind.
    assert_eq!(guess("[guidance.initial_guess]\n"), InitialGuess::Reference);
    let faults = |text: &str| {
        let p = Scenario::from_toml_str(text)
            .unwrap_or_else(|e| panic!("{text}\n{e}"))
            .perturbation;
        (p.alpha_fault, p.beta_fault)
    };
    assert_eq!(
        faults("[perturbation.alpha_fault]\n[perturbation.beta_fault]\n"),
        (ActuatorFault::None, ActuatorFault::None)
    );
    assert_eq!(
        faults(
            "[perturbation.alpha_fault]\nkind = \"loe\"\nkc = 0.5\n\
                 [perturbation.beta_fault]\nkind = \"lock_in_place\""
        ),
        (ActuatorFault::Loe { kc: 0.5 }, ActuatorFault::LockInPlace)
    );
}

#[test]
fn scenario_key_of_another_kind_is_named_with_both_kinds() {
    let e = Scenario::from_toml_str("[perturbation.alpha_fault]\nkind = \"none\"\nkc = 0.5")
        .unwrap_err();
    let m = e.to_string();
    assert!(
        m.contains(
            "perturbation.alpha_fault.kc does not apply to kind \"none\" (kind \"none\" \
                 takes no key besides kind; kc belongs to kind \"loe\")"
        ),
        "{m}"
    );
    // toml's position points at the table.
    assert!(m.contains("line 1"), "{m}");
    let e = Scenario::from_toml_str(
        "name = \"x\"\n[guidance.initial_guess]\nkind = \"reference\"\nalpha_deg = 0.0",
    )
    .unwrap_err();
    let m = e.to_string();
    assert!(
        m.contains(
            "guidance.initial_guess.alpha_deg does not apply to kind \"reference\" \
                 (kind \"reference\" takes no key besides kind; alpha_deg belongs to kind \
                 \"constant\")"
        ) && m.contains("line 2"),
        "{m}"
    );
    // The types read on their own (not as a scenario table) name the bare key.
    let e = toml::from_str::<ActuatorFault>("kind = \"float\"\nkc = 1.0").unwrap_err();
    assert!(
        e.message()
            .starts_with("kc does not apply to kind \"float\""),
        "{e}"
    );
    let e = toml::from_str::<InitialGuess>("kind = \"constant\"").unwrap_err();
    assert_eq!(e.message(), "tf_s is required when kind = \"constant\"");
    assert_eq!(
        toml::from_str::<InitialGuess>("kind = \"constant\"\ntf_s = 1.0").unwrap(),
        InitialGuess::Constant {
            alpha_deg: 0.0,
            beta_deg: 0.0,
            tf_s: 1.0
        }
    );
}

#[test]
fn every_guidance_mode_is_a_scenario_mode_and_round_trips() {
    // One mode type: each of its names is a valid `guidance.mode` and is written back.
    for &m in GuidanceMode::ALL {
        let s = Scenario::from_toml_str(&format!("[guidance]\nmode = \"{m}\"")).unwrap();
        assert_eq!(s.guidance.mode, m);
        assert_eq!(Scenario::from_toml_str(&s.to_toml_string()).unwrap(), s);
    }
}

#[test]
fn conditions_are_parsed_on_load_and_written_by_name() {
    let s = Scenario::from_toml_str("[guidance]\nprimary = [\"V\", \"h\"]").unwrap();
    assert_eq!(s.primary(), [Condition::V, Condition::H]);
    assert!(s.to_toml_string().contains("primary = [\"V\", \"h\"]"));
    let e = Scenario::from_toml_str("[guidance]\nsecondary = [\"lon\", \"LON\"]").unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("guidance.secondary: unknown condition `LON`"),
        "{msg}"
    );
    assert!(msg.contains(&condition_names()), "{msg}");
}

/// Wrong types, unknown keys and unknown names: (TOML, texts the message must hold: the
/// dotted key, what it takes, what to do, the line).
const WRONG_VALUES: &[(&str, &[&str])] = &[
    (
        "[guidance]\nnodes = -1",
        &[
            "guidance.nodes = -1",
            "line 2",
            "an integer in [2, 64]",
            "default 10",
        ],
    ),
    (
        "[guidance]\nnodes = \"ten\"",
        &[
            "guidance.nodes = \"ten\"",
            "an integer in [2, 64]",
            "change the value",
        ],
    ),
    (
        "vehicle = 5",
        &[
            "vehicle = 5",
            "a table with the keys burnout_mass_kg, isp_s, thrust_n",
            "write [vehicle] as a table",
            "leave it out for its defaults",
        ],
    ),
    (
        "[perturbation]\nkT = \"low\"",
        &[
            "perturbation.kT = \"low\"",
            "a number in (0, 3]",
            "default 1.0",
        ],
    ),
    (
        "[perturbation.alpha_fault]\nkind = \"loe\"\nkc = true",
        &[
            "perturbation.alpha_fault.kc = true",
            "line 3",
            "a number in [0, 3]",
        ],
    ),
    (
        "[guidance.tolerances]\nh_m = \"1\"",
        &["guidance.tolerances.h_m", "a number > 0"],
    ),
    (
        "[guidance]\nmode = \"nonlinear\"",
        &[
            "guidance.mode = \"nonlinear\"",
            "one of \"unguided\", \"linear\", \"qp\"",
            "default \"linear\"",
        ],
    ),
    (
        "[target]\ncompute_reference = 1",
        &["target.compute_reference = 1", "true or false"],
    ),
    (
        "name = \"x\"\n[guidance]\nnodez = 10",
        &[
            "guidance.nodez (line 3): unknown key",
            "[guidance] takes nodes, period_ticks,",
            "check its spelling or remove it",
        ],
    ),
    (
        "[guidanse]\nnodes = 10",
        &[
            "guidanse (line 1): unknown key",
            "the top level takes name, vehicle,",
        ],
    ),
];

#[test]
fn wrong_values_name_the_key_what_it_takes_and_what_to_do() {
    for (input, needles) in WRONG_VALUES {
        let e = Scenario::from_toml_str(input).unwrap_err();
        assert_eq!(kind(&e), "Parse", "{input}: {e}");
        let m = e.to_string();
        for needle in *needles {
            assert!(
                m.contains(needle),
                "message lacks `{needle}`; input:\n{input}\nerror: {m}"
            );
        }
        // The Rust type serde names is not what a user is told.
        for rust in ["usize", "f64", "struct", "expected a boolean"] {
            assert!(!m.contains(rust), "{input}: {m}");
        }
    }
}

#[test]
fn a_quoted_range_is_the_validators_own() {
    // The range the type error quotes is the one the validator gives for an in-type value.
    let typed = Scenario::from_toml_str("[plant]\nrate_hz = \"fast\"").unwrap_err();
    let ranged = Scenario::from_toml_str("[plant]\nrate_hz = 0").unwrap_err();
    let ConfigError::OutOfRange { allowed, .. } = ranged else {
        panic!("{ranged}")
    };
    assert!(typed.to_string().contains(&allowed), "{typed} / {allowed}");
}
