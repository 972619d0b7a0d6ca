//! The layout the viewer opens on: the seed's figures (tracking with references, surfaces
//! with limits), network norms, rates and latency, without arranging panels by hand.

use rerun::blueprint::components::{PanelState, PlayState};
use rerun::blueprint::{
    Blueprint, BlueprintPanel, Horizontal, SelectionPanel, Tabs, TextDocumentView, TextLogView,
    TimePanel, TimeSeriesView, Vertical,
};

fn series(name: &str, origin: &str) -> TimeSeriesView {
    TimeSeriesView::new(name).with_origin(origin)
}

/// The recording's blueprint.
pub fn layout() -> Blueprint {
    let tracking = Horizontal::new([
        series(
            "alpha [deg]: state, reference, measured",
            "tracking/alpha_deg",
        )
        .into(),
        series("beta [deg]", "tracking/beta_deg").into(),
        series("phi [deg]", "tracking/phi_deg").into(),
    ]);
    let surfaces = Horizontal::new([
        series(
            "elevator [deg]: commanded, actual, limits",
            "surfaces/elevator_deg",
        )
        .into(),
        series("aileron [deg]", "surfaces/aileron_deg").into(),
        series("rudder [deg]", "surfaces/rudder_deg").into(),
    ]);
    let lower = Horizontal::new([
        series("NN weight norms", "nn/norm").into(),
        series("body rates and virtual control [deg/s]", "rates").into(),
        // Entity filters only take `/**` at the end, so the p99 series are listed one by one.
        TimeSeriesView::new("latency p99 per second [us] (hil run; empty for hil sim)")
            .with_origin("latency")
            .with_contents(
                latency::MEASUREMENTS
                    .iter()
                    .filter(|(name, _)| !name.starts_with("compute_"))
                    .map(|(name, _)| format!("+ /latency/{name}/p99_us")),
            )
            .into(),
    ]);
    // One view per quantity: altitude (10^4 ft) and throttle (0..1) share no scale.
    let flight = Horizontal::new([
        series("Vt [ft/s]", "flight/vt_ft_s").into(),
        series("altitude [ft]", "flight/altitude_ft").into(),
        series("theta [deg]", "flight/theta_deg").into(),
        series("throttle [0..1]", "flight/throttle").into(),
        series("power [%]", "flight/power_pct").into(),
    ])
    .with_name("flight: Vt, altitude, theta, throttle, power");
    let other = Tabs::new([
        flight.into(),
        series("AME [%]", "ame").into(),
        series("prediction errors", "nn").into(),
        Horizontal::new([
            series("hidden-layer spread across units", "nn/hidden_sd_units").into(),
            series("hidden-unit spread over the steps", "nn/hidden_sd_steps").into(),
            series("weight change from the initial draw", "nn/change_rel").into(),
        ])
        .with_name("what the networks do")
        .into(),
        series("latency, all percentiles [us]", "latency").into(),
        Horizontal::new([
            series(
                "surface |rate| [deg/s] and rate limits",
                "surfaces/abs_rate_deg_s",
            )
            .into(),
            series(
                "command rate / rate limit",
                "surfaces/command_rate_over_limit",
            )
            .into(),
            series(
                "oscillation amplitude [deg]",
                "surfaces/oscillation/amplitude_deg",
            )
            .into(),
            series(
                "oscillation frequency [Hz]",
                "surfaces/oscillation/frequency_hz",
            )
            .into(),
        ])
        .with_name("surface instruments")
        .into(),
        TextLogView::new("events: damage, deadline misses, limit cycles")
            .with_origin("events")
            .into(),
        TextDocumentView::new("config").with_origin("config").into(),
    ]);
    Blueprint::new(Vertical::new([
        tracking.into(),
        surfaces.into(),
        lower.into(),
        other.into(),
    ]))
    // The plots need the width; the panels are one click away. Following the newest data
    // shows a live run as it flies and a finished recording at its end.
    .with_blueprint_panel(BlueprintPanel::new().with_state(PanelState::Collapsed))
    .with_selection_panel(SelectionPanel::new().with_state(PanelState::Collapsed))
    .with_time_panel(
        TimePanel::new()
            .with_state(PanelState::Collapsed)
            .with_timeline("sim_time")
            .with_play_state(PlayState::Following),
    )
}
