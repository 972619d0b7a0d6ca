//! The layout the viewer opens on: the seed's figures (tracking with references, surfaces
//! with limits), network norms, rates and latency, without arranging panels by hand.

use rerun::blueprint::{
    Blueprint, Horizontal, Tabs, TextDocumentView, TextLogView, TimeSeriesView, Vertical,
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
        TimeSeriesView::new("latency p99 [us]")
            .with_origin("latency")
            .with_contents(["+ latency/**/p99_us"])
            .into(),
    ]);
    let other = Tabs::new([
        series("flight: Vt, altitude, theta, throttle, power", "flight").into(),
        series("AME [%]", "ame").into(),
        series("prediction errors", "nn").into(),
        series("latency, all percentiles [us]", "latency").into(),
        TextLogView::new("events: damage, deadline misses")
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
}
