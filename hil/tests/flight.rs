//! Flight tests of the controller through the in-process reference simulation: what a
//! user of the seed's results relies on (`controller.md` section 8 and its targets).

use f16_model::{CONTROL_LIMITS, Control};
use hil::sim::{SimOutcome, simulate};
use report::metrics::FlightSummary;
use scenario::{NnMode, Scenario};

fn run(s: &Scenario) -> (SimOutcome, Vec<Control>) {
    let mut commands = Vec::new();
    let out = simulate(s, |r| {
        if let Some(c) = &r.controller {
            commands.push(c.command);
        }
        Ok(())
    })
    .expect("simulate");
    (out, commands)
}

fn with_nn(mut s: Scenario, nn: NnMode) -> Scenario {
    s.controller.nn = nn;
    s
}

fn post(f: &FlightSummary) -> [f64; 3] {
    let t = &f.tracking;
    [t.alpha, t.beta, t.phi].map(|c| c.rms_post_deg.expect("damage in scenario"))
}

#[test]
fn case1_networks_beat_the_baseline_and_meet_the_targets() {
    let s = scenario::builtin("case1").unwrap();
    let (nn, _) = run(&with_nn(s.clone(), NnMode::On));
    let (base, _) = run(&with_nn(s, NnMode::Off));
    assert!(nn.diverged.is_none() && base.diverged.is_none());
    let [a, _, p] = post(&nn.flight);
    let [ab, _, _] = post(&base.flight);
    // The targets of the defaults chosen by measurement (README, "What the networks do").
    assert!(a <= 0.025, "alpha rms post {a}");
    assert!(ab / a >= 5.0, "improvement {}", ab / a);
    assert!(p <= 1.4, "phi rms post {p}");
    let beta = nn.flight.tracking.beta.max_deg;
    assert!(beta <= 1.2, "beta max {beta}");
    for (i, (n, b)) in post(&nn.flight).iter().zip(post(&base.flight)).enumerate() {
        assert!(n < &b, "channel {i}: nn {n} not better than baseline {b}");
    }
    // The hidden layers do vary: the networks are functions of the state, not biases.
    let f = nn.flight.nn.expect("networks");
    for (name, n) in [("nn1", f.nn1), ("nn2", f.nn2)] {
        assert!(n.hidden_sd_steps >= 0.10, "{name}: {n:?}");
        assert!(n.residual_r2.is_some_and(|r| r > 0.9), "{name}: {n:?}");
    }
}

#[test]
fn with_the_specs_defaults_every_hidden_unit_sits_at_one_half() {
    // controller.md's values (inputs unscaled, weights +-1e-4): the pre-activations stay
    // within +-2e-4, so each network is a one-step adaptive bias. It still tracks.
    let s = scenario::builtin("case1_spec_defaults").unwrap();
    let (out, _) = run(&s);
    let f = out.flight.nn.expect("networks");
    for n in [f.nn1, f.nn2] {
        assert!(
            n.hidden_sd_steps < 1e-3 && n.hidden_sd_units < 1e-3,
            "{n:?}"
        );
    }
    let [a, _, _] = post(&out.flight);
    assert!(a <= 0.025, "alpha rms post {a}");
}

#[test]
fn sensor_noise_with_the_default_networks_does_not_make_the_surfaces_chatter() {
    let s = scenario::builtin("sensor_noise").unwrap();
    let (nn, _) = run(&with_nn(s.clone(), NnMode::On));
    let (base, _) = run(&with_nn(s, NnMode::Off));
    let [a, _, _] = post(&nn.flight);
    assert!(a <= 0.03, "alpha rms post {a}");
    let (u, b) = (&nn.flight.surfaces, &base.flight.surfaces);
    assert!(
        u.rudder.rms_rate_deg_s <= 1300.0,
        "{}",
        u.rudder.rms_rate_deg_s
    );
    for (name, n, off) in [
        ("elevator", u.elevator, b.elevator),
        ("aileron", u.aileron, b.aileron),
        ("rudder", u.rudder, b.rudder),
    ] {
        // At most 2 % of the time, or (the aileron, which the roll with half an aileron
        // saturates 3.5 % of the time with or without networks and noise) no more than the
        // networks-off law.
        let allowed = 0.02f64.max(off.saturated_fraction + 0.005);
        assert!(
            n.saturated_fraction <= allowed,
            "{name} at its limit {} (networks off {})",
            n.saturated_fraction,
            off.saturated_fraction
        );
    }
}

#[test]
fn frozen_weights_learned_on_case1_help_on_a_new_manoeuvre() {
    let dir = std::env::temp_dir().join(format!("hil-frozen-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let weights = dir.join("w.json");
    let mut learn = scenario::builtin("case1").unwrap();
    learn.controller.save_weights = Some(weights.clone());
    run(&learn);
    let s = scenario::builtin("new_manoeuvre").unwrap();
    let mut frozen = with_nn(s.clone(), NnMode::Frozen);
    frozen.controller.load_weights = Some(weights);
    let (f, _) = run(&frozen);
    let (off, _) = run(&with_nn(s, NnMode::Off));
    let _ = std::fs::remove_dir_all(&dir);
    let ([fa, _, fp], [oa, _, op]) = (post(&f.flight), post(&off.flight));
    assert!(fa / oa <= 0.95, "alpha: frozen {fa} vs off {oa}");
    assert!(fp / op <= 1.15, "phi: frozen {fp} vs off {op}");
    // Frozen means frozen.
    let nn = f.flight.nn.expect("networks");
    assert_eq!(nn.nn1.w_change_rel, 0.0);
    assert_eq!(nn.nn2.v_change_rel, 0.0);
}

fn within_limits(c: &Control) -> bool {
    c.as_array()
        .iter()
        .zip(CONTROL_LIMITS.range)
        .all(|(v, (lo, hi))| v.is_finite() && *v >= lo && *v <= hi)
}

/// Scenarios with realistic actuators in which the seed's law (`controller.law =
/// "shin_kim"`) departs (README, "Scenario results"): `(name, networks on departs, networks
/// off departs)`. Their own law (INDI) flies each to the end.
const SEED_LAW_DEPARTS: [(&str, bool, bool); 3] = [
    ("case1_f16_act", true, false),
    ("sensor_noise_f16_act", true, false),
    ("delay_50ms_f16_act", true, true),
];

/// high_alpha_40_hold is left out: with the throttle at trim the held 40 deg pull takes
/// the aircraft to a vertical climb and bleeds its speed below the envelope (README, "High
/// alpha"). Its own test below pins that behaviour, and the full-throttle variant. The
/// realistic-actuator scenarios are flown with their own law and with the seed's: where
/// the seed's departs, the departure is caught, named and ends the run with every command
/// within limits.
#[test]
fn every_scenario_flies_to_the_end_with_commands_within_limits() {
    for (name, _) in scenario::BUILTIN
        .iter()
        .filter(|(n, _)| *n != "high_alpha_40_hold")
    {
        let own = scenario::builtin(name).unwrap();
        let departs = SEED_LAW_DEPARTS.iter().find(|d| d.0 == *name);
        let mut laws = vec![(own.clone(), None)];
        if let Some(d) = departs {
            let mut seed = own.clone();
            seed.controller.law = scenario::Law::ShinKim;
            laws.push((seed, Some(*d)));
        }
        for (s, departs) in laws {
            let law = s.controller.law.name();
            for nn in [NnMode::On, NnMode::Off] {
                let (out, commands) = run(&with_nn(s.clone(), nn));
                assert!(
                    commands.iter().all(within_limits),
                    "{name} {law} {nn:?}: command out of limits"
                );
                let expected = departs.is_some_and(|d| if nn == NnMode::On { d.1 } else { d.2 });
                if expected {
                    let (t, reason) = out.diverged.expect("a departure");
                    assert!(
                        t > 0.0 && reason.contains("outside"),
                        "{name} {law} {nn:?}: {reason}"
                    );
                    continue;
                }
                assert!(
                    out.diverged.is_none(),
                    "{name} {law} {nn:?}: {:?}",
                    out.diverged
                );
                assert_eq!(out.flight.frames, s.frames(), "{name}");
                assert_eq!(commands.len() as u64, s.frames() / s.decimation());
            }
        }
    }
}

/// The actuator-aware default on the F-16's actuators (README, "Laws for real actuators"):
/// it tracks alpha after the damage (0.068 deg rms measured; the seed's law departs), with
/// no limit cycle, commands at under half of each surface's rate limit and surfaces at a
/// rate limit under 5 % of the time; networks off track worse.
#[test]
fn the_default_law_flies_case1_on_the_f16_actuators() {
    let s = scenario::builtin("case1_f16_act").unwrap();
    assert_eq!(s.controller.law, scenario::Law::Indi);
    let (on, _) = run(&s);
    let (off, _) = run(&with_nn(s.clone(), NnMode::Off));
    assert!(on.diverged.is_none(), "{:?}", on.diverged);
    let [alpha, _, _] = post(&on.flight);
    let [alpha_off, _, _] = post(&off.flight);
    assert!(alpha < 0.12, "alpha rms post {alpha}");
    assert!(alpha_off > 2.0 * alpha, "off {alpha_off} vs on {alpha}");
    let sf = &on.flight.surfaces;
    for (n, u) in [
        ("elevator", sf.elevator),
        ("aileron", sf.aileron),
        ("rudder", sf.rudder),
    ] {
        assert!(!u.oscillation.limit_cycle, "{n}: {:?}", u.oscillation);
        assert!(
            u.rms_rate_over_limit < 0.5,
            "{n}: {}",
            u.rms_rate_over_limit
        );
        let limited = u.rate_limited_fraction.expect("a rate limit");
        assert!(limited < 0.05, "{n}: at its rate limit {limited}");
    }
}

/// INDI's effectiveness estimate (README, "Laws for real actuators"): on case1_act40 it finds
/// what the damage and the model's control error leave of the elevator and the aileron
/// (0.5 / 1.2 = 0.42 of the model's; 0.38 and 0.41 measured), and what it buys is tracking:
/// alpha 0.040 deg against 0.066 with the model's G2 as it is.
#[test]
fn indi_finds_the_damaged_surfaces_and_tracks_better_for_it() {
    let s = scenario::builtin("case1_act40").unwrap();
    assert_eq!(s.controller.law, scenario::Law::Indi);
    let (on, _) = run(&s);
    let e = on
        .flight
        .controller
        .fast_estimator
        .expect("INDI's estimate");
    let truth = 0.5 / 1.2;
    for (n, eta) in [
        ("elevator", e.elevator_effectiveness_final),
        ("aileron", e.aileron_effectiveness_final),
    ] {
        assert!(
            (eta / truth - 1.0).abs() < 0.15,
            "{n}: {eta} against {truth}"
        );
    }
    let mut fixed = s.clone();
    fixed.controller.actuator_aware.indi_estimator.kind = scenario::EstimatorKind::None;
    let (off, _) = run(&fixed);
    assert!(off.flight.controller.fast_estimator.is_none());
    let [alpha, _, _] = post(&on.flight);
    let [alpha_fixed, _, _] = post(&off.flight);
    assert!(
        alpha < 0.75 * alpha_fixed,
        "estimated {alpha} against the model's G2 {alpha_fixed}"
    );
}

/// Farrell's compensated errors (`adaptation = "compensated"`) are what they say: in the
/// command-filtered law the fast loop's `e2bar(k+1) - K2 e2bar(k)` is exactly the part of
/// the measured rate change that the model (with the copy's surface positions) and network 2
/// did not predict, so the actuators' lag and rate limits are in `xi2` and not in what the
/// networks learn, and `xi2` is not zero (the lag alone makes it so).
#[test]
fn the_compensated_errors_leave_the_actuators_out() {
    let mut s = scenario::builtin("case1_f16_act").unwrap();
    s.controller.law = scenario::Law::CommandFiltered;
    s.controller.actuator_aware.adaptation = scenario::Adaptation::Compensated;
    // The pitch-up, with the networks learning slowly: this adaptation departs at the
    // default gains (README, "Laws for real actuators"), and the identity holds either way.
    s.duration_s = 2.9;
    for n in [&mut s.controller.nn1, &mut s.controller.nn2] {
        n.gain_w = 0.002;
        n.gain_v = 0.002;
    }
    let t = s.rates.controller_period_s;
    let k2 = s
        .controller
        .actuator_aware
        .fast_bandwidth_rad_s
        .map(|w| (-w * t).exp());
    let mut steps = Vec::new();
    simulate(&s, |r| {
        if let (Some(c), Some(y)) = (&r.controller, &r.measured) {
            let x2 = [
                y[f16_model::idx::P_RAD_S],
                y[f16_model::idx::Q_RAD_S],
                y[f16_model::idx::R_RAD_S],
            ];
            steps.push((x2, *c));
        }
        Ok(())
    })
    .expect("simulate");
    assert!(steps.len() > 200);
    let mut xi_max = 0.0f64;
    for w in steps.windows(2).skip(1) {
        let ((_, c0), (x2, c1)) = (&w[0], &w[1]);
        assert!(!c0.held && !c1.held);
        for i in 0..3 {
            let innovation = c1.eps2[i] - k2[i] * c0.eps2[i];
            let unpredicted = x2[i] - c0.nominal2[i] - c0.nn2_output[i];
            assert!(
                (innovation - unpredicted).abs() < 1e-9 * (1.0 + unpredicted.abs()),
                "axis {i}: {innovation} against {unpredicted}"
            );
            assert!(x2[i].abs() < 2.0, "axis {i}: {} rad/s", x2[i]);
            let e2 = x2[i] - c1.virtual_rates_rad_s[i];
            xi_max = xi_max.max((e2 - c1.eps2[i]).abs());
        }
    }
    assert!(xi_max > 1e-4, "xi2 at most {xi_max} rad/s");
}

/// The seed's law stays the default where nothing says otherwise, and the actuator-aware
/// laws change the flight only when chosen.
#[test]
fn the_seed_law_is_the_default_and_the_others_differ() {
    let case1 = scenario::builtin("case1").unwrap();
    assert_eq!(case1.controller.law, scenario::Law::ShinKim);
    let digest = |s: &Scenario| run(s).0.flight.trajectory_digest.clone();
    let seed = digest(&case1);
    for law in [scenario::Law::CommandFiltered, scenario::Law::Indi] {
        let mut s = case1.clone();
        s.controller.law = law;
        assert_ne!(digest(&s), seed, "{}", law.name());
    }
}

#[test]
fn the_40_deg_hold_departs_at_trim_throttle_and_completes_at_full_throttle() {
    let s = scenario::builtin("high_alpha_40_hold").unwrap();
    for nn in [NnMode::On, NnMode::Off] {
        let (out, commands) = run(&with_nn(s.clone(), nn));
        let (t, reason) = out.diverged.expect("departure");
        assert!(t > 6.0 && reason.contains("vt"), "{nn:?}: {t} {reason}");
        assert!(commands.iter().all(within_limits));
        let mut full = with_nn(s.clone(), nn);
        full.controller.throttle = scenario::ThrottleMode::Max;
        let (out, commands) = run(&full);
        assert!(
            out.diverged.is_none(),
            "{nn:?} at full throttle: {:?}",
            out.diverged
        );
        assert!(
            commands
                .iter()
                .all(|c| c.throttle == 1.0 && within_limits(c))
        );
    }
}

#[test]
fn same_seed_same_digest_other_seed_other_digest_with_noise() {
    let s = scenario::builtin("sensor_noise").unwrap();
    let (a, _) = run(&s);
    let (b, _) = run(&s);
    assert_eq!(a.flight.trajectory_digest, b.flight.trajectory_digest);
    let mut other = s.clone();
    other.seed += 1;
    let (c, _) = run(&other);
    assert_ne!(a.flight.trajectory_digest, c.flight.trajectory_digest);
}

#[test]
fn a_20_ms_controller_period_still_tracks() {
    let mut s = scenario::builtin("case1").unwrap();
    s.rates.controller_period_s = 0.02;
    s.validate().unwrap();
    let (out, _) = run(&s);
    assert!(out.diverged.is_none());
    let [a, b, p] = post(&out.flight);
    assert!(
        a < 0.1 && b < 0.5 && p < 3.0,
        "T = 20 ms: alpha {a} beta {b} phi {p}"
    );
}

#[test]
fn network_weights_stay_bounded_over_a_long_run() {
    // Theorem 1: weights are uniformly ultimately bounded. Fly case1 for 60 s (the
    // manoeuvre and the damage are over by 9 s): after the manoeuvre no norm sets a new
    // peak, and every peak stays far below 1.
    let mut s = scenario::builtin("case1").unwrap();
    s.duration_s = 60.0;
    let mut peak_manoeuvre = [0.0f64; 4];
    let mut peak_after = [0.0f64; 4];
    simulate(&s, |r| {
        if let Some(c) = &r.controller {
            let peak = if r.frame < 15_000 {
                &mut peak_manoeuvre
            } else {
                &mut peak_after
            };
            for i in 0..4 {
                peak[i] = peak[i].max(c.nn_norms[i]);
            }
        }
        Ok(())
    })
    .unwrap();
    // V is a random-feature layer (uniform in [-1, 1]): its norm is set by its draw, about
    // sqrt(inputs x neurons / 3); W starts at 0 and stays small.
    let v0 = [
        (10.0f64 * 100.0 / 3.0).sqrt(),
        (16.0f64 * 100.0 / 3.0).sqrt(),
    ];
    for i in 0..4 {
        assert!(
            peak_after[i] <= peak_manoeuvre[i] * (1.0 + 1e-9),
            "norm {i}: {} after 15 s vs peak {} during the manoeuvre",
            peak_after[i],
            peak_manoeuvre[i]
        );
        let bound = if i % 2 == 1 { 1.2 * v0[i / 2] } else { 1.0 };
        assert!(
            peak_manoeuvre[i] < bound,
            "norm {i} peaked at {}",
            peak_manoeuvre[i]
        );
    }
}

fn tracking_figures(f: &FlightSummary) -> Vec<(String, f64)> {
    let t = &f.tracking;
    let mut v = Vec::new();
    for (name, c) in [("alpha", t.alpha), ("beta", t.beta), ("phi", t.phi)] {
        v.push((format!("{name} rms pre"), c.rms_pre_deg.unwrap()));
        v.push((format!("{name} rms post"), c.rms_post_deg.unwrap()));
        v.push((format!("{name} max"), c.max_deg));
    }
    v
}

#[test]
fn delay_compensation_disabled_is_bit_identical_and_zero_delay_is_the_plain_law() {
    let plain = scenario::builtin("case1").unwrap();
    let (reference, _) = run(&plain);
    let mut off = plain.clone();
    off.controller.delay_compensation = scenario::DelayCompensation {
        enabled: false,
        delay_s: 0.1,
        include_actuator: true,
        ..Default::default()
    };
    off.validate().unwrap();
    assert_eq!(
        run(&off).0.flight.trajectory_digest,
        reference.flight.trajectory_digest
    );
    let mut zero = plain.clone();
    zero.controller.delay_compensation = scenario::DelayCompensation {
        enabled: true,
        delay_s: 0.0,
        include_actuator: false,
        ..Default::default()
    };
    zero.validate().unwrap();
    let (z, _) = run(&zero);
    for ((name, a), (_, b)) in tracking_figures(&z.flight)
        .iter()
        .zip(tracking_figures(&reference.flight))
    {
        assert!(
            (a - b).abs() <= 0.01 * b.abs().max(1e-9),
            "{name}: {a} vs plain {b}"
        );
    }
}

#[test]
fn at_100_ms_the_compensated_law_beats_the_plain_one_on_every_tracking_figure() {
    for nn in [NnMode::On, NnMode::Off] {
        let (plain, _) = run(&with_nn(scenario::builtin("delay_100ms").unwrap(), nn));
        let (comp, commands) = run(&with_nn(scenario::builtin("delay_100ms_comp").unwrap(), nn));
        assert!(comp.diverged.is_none() && commands.iter().all(within_limits));
        for ((name, c), (_, p)) in tracking_figures(&comp.flight)
            .iter()
            .zip(tracking_figures(&plain.flight))
        {
            assert!(
                c < &p,
                "{nn:?} {name}: compensated {c} not better than plain {p}"
            );
        }
        // controller.md's prototype, networks off, nominal fast model: alpha 0.45 deg,
        // phi 2.9 deg, surfaces at a limit <= 3 % of the time.
        if nn == NnMode::Off {
            let (comp, _) = run(&with_nn(delayed(0.1, scenario::EstimatorKind::None), nn));
            let [a, _, p] = post(&comp.flight);
            assert!(a < 0.5 && p < 3.2, "alpha {a} phi {p}");
            let s = &comp.flight.surfaces;
            for u in [s.elevator, s.aileron, s.rudder] {
                assert!(u.saturated_fraction <= 0.03, "{}", u.saturated_fraction);
            }
        }
    }
}

fn delayed(delay_s: f64, kind: scenario::EstimatorKind) -> Scenario {
    let mut s = scenario::builtin("delay_100ms_comp").unwrap();
    s.actuator.delay_s = delay_s;
    s.controller.delay_compensation.delay_s = delay_s;
    s.controller.delay_compensation.fast_estimator.kind = kind;
    s.validate().unwrap();
    s
}

#[test]
fn the_effectiveness_estimator_holds_the_delay_targets_to_120_ms() {
    // Networks on: alpha RMS after damage <= 0.25 deg, phi <= 3 deg, |beta| <= 2 deg, every
    // surface at its limit <= 10 % of the time; the nominal fast model misses them at 100 ms.
    for delay in [0.1, 0.12] {
        let (out, commands) = run(&delayed(delay, scenario::EstimatorKind::Rls));
        assert!(out.diverged.is_none() && commands.iter().all(within_limits));
        let [a, _, p] = post(&out.flight);
        let b = out.flight.tracking.beta.max_deg;
        let s = &out.flight.surfaces;
        let worst = [s.elevator, s.aileron, s.rudder]
            .map(|u| u.saturated_fraction)
            .into_iter()
            .fold(0.0, f64::max);
        assert!(
            a <= 0.25 && p <= 3.0 && b <= 2.0 && worst <= 0.10,
            "{delay} s: alpha {a} phi {p} beta {b} saturated {worst}"
        );
    }
    let (nominal, _) = run(&delayed(0.1, scenario::EstimatorKind::None));
    let [a, _, _] = post(&nominal.flight);
    assert!(a > 0.25, "the nominal fast model at 100 ms: alpha {a}");
}

#[test]
fn the_estimator_sees_the_damage() {
    // Relative to the nominal model (whose control derivatives are 20 % too strong): before
    // the damage at 5 s the estimate is near 1/1.2; the damage (elevator and aileron to 0.5,
    // rudder to 0.7) takes every surface's estimate down.
    let s = delayed(0.1, scenario::EstimatorKind::Rls);
    let mut before = [0.0; 3];
    let out = simulate(&s, |r| {
        if let Some(c) = &r.controller
            && r.frame == 4900
        {
            before = c.effectiveness;
        }
        Ok(())
    })
    .unwrap();
    let e = out.flight.controller.fast_estimator.expect("estimator on");
    let after = [
        e.elevator_effectiveness_final,
        e.aileron_effectiveness_final,
        e.rudder_effectiveness_final,
    ];
    assert!(
        (0.75..0.95).contains(&before[0]),
        "elevator before: {before:?}"
    );
    for i in 0..3 {
        assert!(
            after[i] < 0.85 * before[i],
            "surface {i}: {before:?} -> {after:?}"
        );
    }
    // Without delay compensation there is no estimator, and case1 is the seed's law.
    let (c1, _) = run(&scenario::builtin("case1").unwrap());
    assert!(c1.flight.controller.fast_estimator.is_none());
}
