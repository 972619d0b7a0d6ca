use super::*;

fn p(text: &str) -> Result<Scenario, ScenarioError> {
    parse(text, Path::new("test.toml"))
}

const MINIMAL: &str = r#"
name = "t"
duration_s = 2.0
[flight]
vt_ft_s = 600.0
altitude_ft = 10000.0
[manoeuvre]
"#;

#[test]
fn every_builtin_scenario_loads_and_validates() {
    for (name, _) in BUILTIN {
        let s = builtin(name).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(&s.name, name);
    }
}

/// The defaults: controller.md's values, except where a measurement replaced them (the
/// networks' initialisation, input scaling, V leakage and network 1's low-pass, README
/// "What the networks do"; the conditioning limit, "High alpha").
#[test]
fn defaults_are_the_controller_md_values_or_the_measured_ones() {
    let s = p(MINIMAL).unwrap();
    assert_eq!(s.rates.base_rate_hz, 1000.0);
    assert_eq!(s.rates.controller_period_s, 0.01);
    assert_eq!(s.decimation(), 10);
    assert_eq!(s.controller.k1, [0.9; 3]);
    assert_eq!(s.controller.k2, [0.8; 3]);
    assert_eq!(s.controller.nn1.neurons, 100);
    assert_eq!(s.controller.nn2.gain_w, 0.5);
    assert_eq!(s.controller.nn2.leakage_w, 1e-4);
    assert_eq!(s.controller.nn2.leakage_v, 0.0);
    assert_eq!(
        (s.controller.nn1.init_v_range, s.controller.nn1.init_w_range),
        (1.0, 0.0)
    );
    assert_eq!(s.controller.nn1.output_lowpass, 0.1);
    assert_eq!(s.controller.nn2.output_lowpass, 1.0);
    assert_eq!(s.controller.input_range.angle_rad, 0.5);
    assert_eq!(s.controller.condition_limit, 100.0);
    // A section that gives one field keeps its network's own defaults for the rest.
    let one = p(&format!("{MINIMAL}\n[controller.nn1]\nneurons = 20\n")).unwrap();
    assert_eq!(one.controller.nn1.neurons, 20);
    assert_eq!(one.controller.nn1.output_lowpass, 0.1);
    assert_eq!(one.controller.nn2.output_lowpass, 1.0);
    // The seed's network values are one scenario away.
    let spec = builtin("case1_spec_defaults").unwrap();
    assert_eq!(spec.controller.nn1.init_v_range, 1e-4);
    assert_eq!(spec.controller.nn2.leakage_v, 1e-4);
    assert_eq!(s.controller.filter.alpha.wn_rad_s, 3.0);
    assert_eq!(s.controller.filter.phi.wa_rad_s, 8.0);
    assert_eq!(s.frames(), 2000);
    // Real time keeps the cores polling unless told to leave idle states to the kernel.
    assert_eq!(s.pipeline.realtime.cpu_idle, CpuIdle::Poll);
    let os = p(&format!(
        "{MINIMAL}\n[pipeline.realtime]\ncpu_idle = \"os\"\n"
    ))
    .unwrap();
    assert_eq!(os.pipeline.realtime.cpu_idle, CpuIdle::Os);
    // The controller rehearses its step unless told not to.
    assert!(s.pipeline.realtime.rehearse_controller);
    let cold = p(&format!(
        "{MINIMAL}\n[pipeline.realtime]\nrehearse_controller = false\n"
    ))
    .unwrap();
    assert!(!cold.pipeline.realtime.rehearse_controller);
    // The virtual rates' filter: per axis (yaw slower), or one number for all three.
    let rf = |s: &Scenario| s.controller.actuator_aware.rate_filter.bandwidth_rad_s;
    assert_eq!(rf(&s), [80.0, 80.0, 15.0]);
    let one = p(&format!(
        "{MINIMAL}\n[controller.actuator_aware.rate_filter]\nbandwidth_rad_s = 40.0\n"
    ))
    .unwrap();
    assert_eq!(rf(&one), [40.0; 3]);
}

#[test]
fn case1_commands_and_damage_follow_the_schedule() {
    let s = builtin("case1").unwrap();
    let trim = 2.5;
    assert_eq!(s.command_deg(Channel::Alpha, 0.5, trim), trim);
    assert_eq!(s.command_deg(Channel::Alpha, 1.0, trim), 10.0);
    assert_eq!(s.command_deg(Channel::Alpha, 9.5, trim), trim);
    assert_eq!(s.command_deg(Channel::Phi, 5.0, 0.0), 60.0);
    assert_eq!(s.command_deg(Channel::Phi, 7.0, 0.0), 0.0);
    assert_eq!(s.command_deg(Channel::Beta, 5.0, 0.0), 0.0);
    assert_eq!(s.effectiveness_at(4.999), [1.0; 3]);
    assert_eq!(s.effectiveness_at(5.0), [0.5, 0.5, 0.7]);
    assert_eq!(s.first_damage_s(), Some(5.0));
}

#[test]
fn resolved_config_round_trips_through_toml() {
    for (name, _) in BUILTIN {
        let s = builtin(name).unwrap();
        let again = p(&s.to_toml()).unwrap();
        assert_eq!(s, again, "{name}");
    }
}

/// Each broken variant must fail with the field path (and, for values, the allowed range).
#[test]
fn bad_values_name_the_field_and_the_range() {
    let cases: &[(&str, &str, &str)] = &[
        ("duration_s = 2.0", "duration_s = -1.0", "duration_s"),
        ("duration_s = 2.0", "duration_s = nan", "finite"),
        (
            "[manoeuvre]",
            "[manoeuvre]\n[rates]\ncontroller_period_s = 0.0105",
            "whole number of base frames",
        ),
        (
            "[manoeuvre]",
            "[manoeuvre]\n[controller]\nk1 = [0.9, 1.2, 0.9]",
            "controller.k1[1]",
        ),
        (
            "[manoeuvre]",
            "[manoeuvre]\n[controller.nn2]\nneurons = 0",
            "controller.nn2.neurons",
        ),
        (
            "[manoeuvre]",
            "[manoeuvre]\n[sensor.noise_std]\nalpha_deg = -0.1",
            "sensor.noise_std.alpha_deg",
        ),
        (
            "[manoeuvre]",
            "[manoeuvre]\n[actuator]\ndelay_s = 0.0505",
            "actuator.delay_s",
        ),
        (
            "[manoeuvre]",
            "[manoeuvre]\n[controller.nn1]\ngain_w = 2.0",
            "(0, 2)",
        ),
        (
            "[manoeuvre]",
            "[manoeuvre]\nalpha = [{ at_s = 1.0 }]",
            "manoeuvre.alpha[0]",
        ),
        (
            "[manoeuvre]",
            "[manoeuvre]\nalpha = [{ at_s = 1.0, deg = 80.0 }]",
            "[-10, 45]",
        ),
        (
            "[manoeuvre]",
            "[manoeuvre]\n[[damage]]\nat_s = 1.0\nelevator = 1.5",
            "damage[0].elevator",
        ),
        (
            "[manoeuvre]",
            "[manoeuvre]\n[controller.nn1]\ninput_scale = [1.0, 2.0]",
            "expected 10 values",
        ),
        (
            "[manoeuvre]",
            "[manoeuvre]\n[pipeline]\nmode = \"realtime\"\nwait = \"poll\"",
            "pipeline.wait",
        ),
        (
            "[manoeuvre]",
            "[manoeuvre]\n[pipeline]\nmode = \"realtime\"\nwait = \"spin\"",
            "pipeline.wait",
        ),
        (
            "[manoeuvre]",
            "[manoeuvre]\n[pipeline]\ncontroller = \"external\"\nwait = \"futex\"",
            "\"futex\" needs the built-in controller",
        ),
        (
            "[manoeuvre]",
            "[manoeuvre]\n[pipeline]\nwait = \"spin\"\nspin_wait_us = 5000.0",
            "pipeline.spin_wait_us",
        ),
        (
            "[manoeuvre]",
            "[manoeuvre]\n[controller.actuator_aware.rate_filter]\nbandwidth_rad_s = [80.0, 80.0, 0.0]",
            "controller.actuator_aware.rate_filter.bandwidth_rad_s[2]",
        ),
        (
            "[manoeuvre]",
            "[manoeuvre]\n[pipeline.realtime]\ncpu_idle = \"halt\"",
            "expected `poll` or `os`",
        ),
        (
            "[manoeuvre]",
            "[manoeuvre]\n[controller.nn1]\nmemory_points = 5000",
            "controller.nn1.memory_points",
        ),
        (
            "[manoeuvre]",
            "[manoeuvre]\n[controller.nn2]\nmemory_gain = -1.0",
            "controller.nn2.memory_gain",
        ),
        (
            "[manoeuvre]",
            "[manoeuvre]\n[pipeline]\nplant_budget_us = 1000.0",
            "pipeline.plant_budget_us",
        ),
        (
            "[manoeuvre]",
            "[manoeuvre]\n[pipeline.realtime]\nfifo_priority = { sensor = 120 }",
            "pipeline.realtime.fifo_priority.sensor",
        ),
        (
            "[manoeuvre]",
            "[manoeuvre]\n[pipeline]\nabort_after_consecutive_misses = 0",
            "abort_after_consecutive_misses",
        ),
        (
            "[manoeuvre]",
            "[manoeuvre]\n[pipeline]\nmode = \"realtime\"\nspeed = 0.0",
            "pipeline.speed",
        ),
        (
            "[manoeuvre]",
            "[manoeuvre]\n[pipeline]\nspeed = 0.5",
            "a paced speed needs mode = \"realtime\"",
        ),
    ];
    for (from, to, needle) in cases {
        let text = MINIMAL.replace(from, to);
        let e = p(&text).expect_err(to).to_string();
        assert!(e.starts_with("test.toml"), "{e}");
        assert!(e.contains(needle), "{to}: {e}");
    }
}

#[test]
fn schema_errors_name_the_field_and_line() {
    let unknown = MINIMAL.replace("[manoeuvre]", "[manoeuvre]\n[controller]\nk9 = 1.0");
    let e = p(&unknown).unwrap_err().to_string();
    assert!(
        e.contains("k9") && e.contains("controller") && e.contains(":9:"),
        "{e}"
    );
    let wrong_type = MINIMAL.replace("vt_ft_s = 600.0", "vt_ft_s = \"fast\"");
    let e = p(&wrong_type).unwrap_err().to_string();
    assert!(e.contains("flight.vt_ft_s"), "{e}");
    let missing = MINIMAL.replace("altitude_ft = 10000.0", "");
    let e = p(&missing).unwrap_err().to_string();
    assert!(e.contains("altitude_ft"), "{e}");
    let e = p("").unwrap_err().to_string();
    assert!(e.contains("empty"), "{e}");
    let e = p("this is not toml").unwrap_err().to_string();
    assert!(e.starts_with("test.toml:1"), "{e}");
}

/// Paced real time: the plant's budget must fit in the wall-clock frame (the simulated
/// one over the speed), so a fast speed can refuse a budget a paced one accepts.
#[test]
fn a_fast_speed_must_leave_room_for_the_plants_budget() {
    let mut s = builtin("case1").unwrap();
    s.pipeline.mode = Mode::Realtime;
    s.pipeline.speed = 0.2;
    s.pipeline.plant_budget_us = 4000.0;
    assert!(s.validate().is_ok());
    s.pipeline.speed = 20.0;
    s.pipeline.plant_budget_us = 100.0;
    let e = s.validate().unwrap_err().to_string();
    assert!(e.contains("pipeline.plant_budget_us"), "{e}");
}

#[test]
fn unknown_builtin_lists_the_known_ones() {
    let e = builtin("case9").unwrap_err().to_string();
    assert!(e.contains("case1") && e.contains("sensor_noise"), "{e}");
}

/// `"auto"` is the futex only where every sleeper is one of hil's processes, in either
/// mode; an explicit choice is kept.
#[test]
fn auto_wait_is_futex_with_the_builtin_controller_only() {
    let mut p = Pipeline::default();
    assert_eq!(p.wait, WaitStrategy::Auto);
    assert_eq!(p.wait_strategy(), WaitStrategy::Futex);
    p.controller = ControllerSlot::External;
    assert_eq!(p.wait_strategy(), WaitStrategy::Event);
    p.controller = ControllerSlot::Remote;
    assert_eq!(p.wait_strategy(), WaitStrategy::Event);
    p.controller = ControllerSlot::Builtin;
    p.mode = Mode::Realtime;
    assert_eq!(p.wait_strategy(), WaitStrategy::Futex);
    p.controller = ControllerSlot::External;
    assert_eq!(p.wait_strategy(), WaitStrategy::Event);
    p.controller = ControllerSlot::Builtin;
    p.mode = Mode::Lockstep;
    p.wait = WaitStrategy::Event;
    assert_eq!(p.wait_strategy(), WaitStrategy::Event);
}

#[test]
fn the_reference_file_documents_the_real_defaults() {
    let r = p(include_str!("../../scenarios/reference.toml")).unwrap();
    let mut c = builtin("case1").unwrap();
    c.name = r.name.clone();
    c.description = r.description.clone();
    assert_eq!(r, c);
}

#[test]
fn the_link_endpoint_is_parsed_and_exposure_is_explicit() {
    use crate::pipeline::LinkEndpoint;
    let e = LinkEndpoint::parse("tcp/127.0.0.1:7447").unwrap();
    assert!(e.is_loopback() && e.port == 7447);
    assert_eq!(e.zenoh(true), "tls/127.0.0.1:7447");
    let v6 = LinkEndpoint::parse("tcp/[::1]:9000").unwrap();
    assert!(v6.is_loopback());
    assert_eq!(v6.zenoh(false), "tcp/[::1]:9000");
    assert!(
        !LinkEndpoint::parse("tcp/10.0.0.2:7447")
            .unwrap()
            .is_loopback()
    );
    for bad in ["udp/1.2.3.4:1", "tcp/1.2.3.4", "tcp/1.2.3.4:0", "tcp/:80"] {
        assert!(LinkEndpoint::parse(bad).is_err(), "{bad}");
    }
    let mut s = crate::builtin("case1").unwrap();
    s.pipeline.controller = crate::ControllerSlot::Remote;
    s.pipeline.link.endpoint = "tcp/0.0.0.0:7447".into();
    let e = s.validate().unwrap_err();
    assert_eq!(e.path, "pipeline.link.endpoint");
    assert!(e.allowed.contains("--link-expose"), "{e}");
    s.pipeline.link.expose = true;
    s.validate().unwrap();
}

#[test]
fn differences_name_the_fields() {
    let a = crate::builtin("case1").unwrap();
    let mut b = a.clone();
    assert!(a.differences(&b, &[]).is_empty());
    b.controller.k1[0] += 0.1;
    b.duration_s = 3.0;
    assert_eq!(a.differences(&b, &["duration_s"]), vec!["controller.k1"]);
}

fn set(args: &[&str]) -> Vec<Override> {
    args.iter().map(|a| Override::parse(a).unwrap()).collect()
}

/// `--set` reaches any field, including array elements, and the result equals editing
/// the file by hand.
#[test]
fn overrides_change_what_they_name_and_nothing_else() {
    let base = builtin("case1").unwrap();
    let s = resolve(
        &Source::Builtin("case1".into()),
        &set(&[
            "actuator.delay_s=0.05",
            "damage[0].elevator=0.3",
            "controller.nn=off",
            "seed=7",
            "sensor.noise_std.alpha_deg=0.02",
        ]),
    )
    .unwrap();
    assert_eq!(s.actuator.delay_s, 0.05);
    assert_eq!(s.damage[0].elevator, Some(0.3));
    assert_eq!(s.damage[0].aileron, base.damage[0].aileron);
    assert_eq!(s.controller.nn, NnMode::Off);
    assert_eq!(s.seed, 7);
    let mut by_hand = base.clone();
    by_hand.actuator.delay_s = 0.05;
    by_hand.damage[0].elevator = Some(0.3);
    by_hand.controller.nn = NnMode::Off;
    by_hand.seed = 7;
    by_hand.sensor.noise_std.alpha_deg = 0.02;
    assert_eq!(s, by_hand);
    // One past the end of an array adds an element.
    let s = resolve(
        &Source::Builtin("case1".into()),
        &set(&["damage[1].at_s=8", "damage[1].rudder=0.2"]),
    )
    .unwrap();
    assert_eq!(s.damage.len(), 2);
    assert_eq!(s.damage[1].rudder, Some(0.2));
}

/// A bad override fails like a bad line of a file: the field, the value, the range, and
/// which overrides were in force.
#[test]
fn bad_overrides_name_the_field_and_the_range() {
    let src = Source::Builtin("case1".into());
    let e = resolve(&src, &set(&["damage[0].elevator=1.5"]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("damage[0].elevator") && e.contains("1.5"), "{e}");
    assert!(e.contains("--set damage[0].elevator=1.5"), "{e}");
    let e = resolve(&src, &set(&["actuator.dealy_s=0.1"]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("unknown field `dealy_s`"), "{e}");
    let e = resolve(&src, &set(&["damage[3].elevator=0.5"]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("[3]: the array has 1 element(s)"), "{e}");
    let e = resolve(&src, &set(&["controller.nn=sideways"]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("controller.nn") && e.contains("sideways"), "{e}");
    for bad in [
        "nonsense",
        "=3",
        "a..b=1",
        "damage[x].elevator=1",
        "damage[0=1",
    ] {
        assert!(Override::parse(bad).is_err(), "{bad}");
    }
}

/// A scenario file may name a base and state only what differs; tables merge, arrays
/// replace; a chain that loops is refused.
#[test]
fn a_file_with_a_base_states_only_what_differs() {
    let dir = std::env::temp_dir().join(format!("scenario-base-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("late.toml");
    std::fs::write(
        &f,
        "base = \"case1\"\nname = \"late\"\n[[damage]]\nat_s = 8.0\nelevator = 0.4\n[actuator]\ndelay_s = 0.02\n",
    )
    .unwrap();
    let s = load(&f).unwrap();
    let case1 = builtin("case1").unwrap();
    assert_eq!(s.name, "late");
    assert_eq!(s.damage.len(), 1);
    assert_eq!(
        (s.damage[0].at_s, s.damage[0].elevator, s.damage[0].aileron),
        (8.0, Some(0.4), None)
    );
    assert_eq!(s.actuator.delay_s, 0.02);
    assert_eq!(s.actuator.elevator, case1.actuator.elevator);
    assert_eq!(s.model_error, case1.model_error);
    // A base by path, relative to the file, then overrides on top.
    let g = dir.join("later.toml");
    std::fs::write(&g, "base = \"late.toml\"\nduration_s = 9.0\n").unwrap();
    let s = resolve(&Source::File(g.clone()), &set(&["actuator.delay_s=0.03"])).unwrap();
    assert_eq!(
        (s.name.as_str(), s.duration_s, s.actuator.delay_s),
        ("late", 9.0, 0.03)
    );
    // The written config is a plain scenario: no base, the same values.
    assert_eq!(p(&s.to_toml()).unwrap(), s);
    let h = dir.join("loop.toml");
    std::fs::write(&h, "base = \"loop.toml\"\n").unwrap();
    let e = load(&h).unwrap_err().to_string();
    assert!(e.contains("base") && e.contains("cycle"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// An actuator preset fills in what the file leaves unset, key by key; a surface's own keys
/// win; the realistic built-ins are what their names say; an unknown preset is named with
/// the allowed ones.
#[test]
fn actuator_presets_fill_in_what_is_unset() {
    let f16 = builtin("case1_f16_act").unwrap();
    assert_eq!(f16.actuator.preset, Some(ActuatorPreset::F16));
    assert!(f16.actuator.dynamics);
    let rates: Vec<Option<f64>> = f16
        .actuator
        .surfaces()
        .iter()
        .map(|d| d.rate_limit_deg_s)
        .collect();
    assert_eq!(rates, [Some(60.0), Some(80.0), Some(120.0)]);
    for d in f16.actuator.surfaces() {
        assert_eq!((d.kind, d.wn_rad_s), (ActuatorOrder::FirstOrder, 20.2));
    }
    // Everything else is case1's.
    let case1 = builtin("case1").unwrap();
    assert_eq!(
        (&f16.manoeuvre, &f16.damage, &f16.model_error),
        (&case1.manoeuvre, &case1.damage, &case1.model_error)
    );
    let seed = builtin("case1_act40").unwrap();
    assert!(seed.actuator.dynamics);
    assert_eq!(seed.actuator.elevator, case1.actuator.elevator);
    assert_eq!(seed.actuator.rudder.rate_limit_deg_s, None);
    let delay = builtin("delay_50ms_f16_act_comp").unwrap();
    assert_eq!(delay.actuator.delay_s, 0.05);
    assert_eq!(delay.actuator.aileron.rate_limit_deg_s, Some(80.0));
    assert!(delay.controller.delay_compensation.enabled);
    // A surface's own key beats the preset's; the rest of that surface is the preset's.
    let s = p(&format!(
        "{MINIMAL}[actuator]\npreset = \"f16\"\nrudder = {{ rate_limit_deg_s = 100.0 }}\ndynamics = false\n"
    ))
    .unwrap();
    assert_eq!(s.actuator.rudder.rate_limit_deg_s, Some(100.0));
    assert_eq!(s.actuator.rudder.kind, ActuatorOrder::FirstOrder);
    assert!(!s.actuator.dynamics, "the file's dynamics = false stands");
    // On the command line too.
    let s = resolve(
        &Source::Builtin("case1".into()),
        &set(&["actuator.preset=f16"]),
    )
    .unwrap();
    assert_eq!(s.actuator, f16.actuator);
    let e = p(&format!("{MINIMAL}[actuator]\npreset = \"f15\"\n"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("actuator.preset") && e.contains("\"f16\", \"seed\""),
        "{e}"
    );
}

/// The law is named in the file; an unknown one and an out-of-range actuator-aware setting
/// are refused with the field and what is allowed.
#[test]
fn the_law_and_its_settings_are_checked() {
    let s = p(&format!(
        "{MINIMAL}[controller]\nlaw = \"indi\"\nactuator_aware = {{ fast_bandwidth_rad_s = [8.0, 9.0, 10.0] }}\n"
    ))
    .unwrap();
    assert_eq!(s.controller.law, Law::Indi);
    assert_eq!(
        s.controller.actuator_aware.fast_bandwidth_rad_s,
        [8.0, 9.0, 10.0]
    );
    // Unset sub-keys keep their defaults.
    assert_eq!(
        s.controller.actuator_aware.rate_filter,
        ActuatorAware::default().rate_filter
    );
    let e = p(&format!("{MINIMAL}[controller]\nlaw = \"pid\"\n"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("shin_kim") && e.contains("indi"), "{e}");
    let mut s = crate::builtin("case1_f16_act").unwrap();
    s.controller.actuator_aware.slow_bandwidth_rad_s[1] = 0.0;
    let e = s.validate().unwrap_err();
    assert_eq!(e.path, "controller.actuator_aware.slow_bandwidth_rad_s[1]");
    let mut s = crate::builtin("case1_f16_act").unwrap();
    s.controller.actuator_aware.lead_max_gain = 0.5;
    let e = s.validate().unwrap_err();
    assert_eq!(e.path, "controller.actuator_aware.lead_max_gain");
    assert!(e.allowed.contains('1'), "{e}");
}

#[test]
fn a_controller_fmu_needs_its_path_the_fmu_law_and_the_controller_process() {
    let err = |extra: &str| p(&format!("{MINIMAL}\n{extra}")).unwrap_err().to_string();
    let e = err("[controller]\nlaw = \"fmu\"\n");
    assert!(
        e.contains("controller.fmu.path") && e.contains("required"),
        "{e}"
    );
    let e = err("[controller]\nfmu = { path = \"c.fmu\" }\n");
    assert!(
        e.contains("controller.fmu") && e.contains("shin_kim"),
        "{e}"
    );
    let e = err(
        "[controller]\nlaw = \"fmu\"\nfmu = { path = \"c.fmu\" }\n[pipeline]\ncontroller = \"external\"\n",
    );
    assert!(e.contains("controller.law") && e.contains("builtin"), "{e}");
    let e = err("[controller]\nlaw = \"fmu\"\nfmu = { path = \"c.fmu\", solver = 1 }\n");
    assert!(e.contains("solver"), "{e}");
    let s = p(&format!(
        "{MINIMAL}\n[controller]\nlaw = \"fmu\"\nfmu = {{ path = \"c.fmu\", preload = [\"libpython3.11.so\"] }}\n"
    ))
    .unwrap();
    assert_eq!(s.controller.fmu.unwrap().preload.len(), 1);
}
