//! The default layout stored in every recording, so `rerun ins.rrd` opens ready to read:
//! the Cockpit (horizon and compass), the 3D attitude and the 3D trajectory on the left, the time series
//! (navigation state, raw channels) and the event log on the right.

use super::paths::{self, mode_path, truth_path};
use crate::nav::ModeId;
use crate::sample::RawChannels;
use rerun::blueprint::components::{PanelState, PlayState};
use rerun::blueprint::{
    Blueprint, BlueprintPanel, Horizontal, MapView, SelectionPanel, Spatial2DView, Spatial3DView,
    Tabs, TextLogView, TimePanel, TimeSeriesView, Vertical,
};

/// `truth`: whether the source knows the true state (a simulation): then the plots compare
/// estimate and truth, else they show the estimate alone. `modes`: the navigation modes that
/// run; every plot of a quantity overlays them all.
pub fn default_blueprint(channels: RawChannels, truth: bool, modes: &[ModeId]) -> Blueprint {
    let cockpit = Horizontal::new([
        Spatial2DView::new("Artificial horizon")
            .with_origin(paths::HORIZON)
            .into(),
        Spatial2DView::new("Compass")
            .with_origin(paths::COMPASS)
            .into(),
    ])
    .with_name("Cockpit");
    // The attitude in 3D beside the trajectory: the trajectory's scale follows the position
    // drift, the attitude view's stays fixed (see `attitude_view`).
    let scene = Horizontal::new([
        Spatial3DView::new("Attitude (board ×10, world ENU)")
            .with_origin(paths::ATTITUDE)
            .into(),
        // Two views of the trajectory: the whole path (the tab that opens), and one that
        // follows the estimated board (its origin is the board's translation, its contents
        // what is drawn about the board — the board and the true one, each with a marker of
        // fixed screen size, and the 1σ ellipse — so they stay in sight however far the path
        // runs).
        Tabs::new([
            Spatial3DView::new("Trajectory (world ENU, m)")
                .with_origin(paths::WORLD)
                .into(),
            Spatial3DView::new("Around the board (follows it, m)")
                .with_origin(paths::FOLLOW)
                .with_contents(["$origin/**"])
                .into(),
            // Where fixes carry latitude and longitude: the fixes and the filter on a map
            // (OpenStreetMap tiles, when the viewer is online).
            MapView::new("Map (GPS, filter)")
                .with_origin(paths::MAP)
                .into(),
        ])
        .into(),
    ]);
    let left = Vertical::new([cockpit.into(), scene.into()]).with_row_shares([1.3, 1.0]);

    let series = |name: &str, contents: &[&str]| {
        TimeSeriesView::new(name)
            .with_contents(contents.iter().map(|c| c.to_string()))
            .into()
    };
    // One plot per quantity, overlaying every mode (and the truth): what the filter buys over
    // the levelling is the gap between two lines of one plot.
    let overlay = |name: &str, leaf: &str, with_truth: bool| {
        let mut contents: Vec<String> = modes.iter().map(|&m| mode_path(m, leaf)).collect();
        if with_truth {
            contents.push(truth_path(leaf));
        }
        TimeSeriesView::new(name).with_contents(contents).into()
    };
    // Heading has its own plot: unwrapped, it can run to hundreds of degrees.
    let vs_true = if truth { ": estimated vs true" } else { "" };
    let mut nav_tabs = vec![
        overlay(&format!("Bank (°){vs_true}"), paths::BANK, truth),
        overlay(&format!("Pitch (°){vs_true}"), paths::PITCH, truth),
        overlay(&format!("Heading (°){vs_true}"), paths::HEADING, truth),
        overlay("Gyro bias (°/s)", paths::GYRO_BIAS, truth),
    ];
    if modes.contains(&ModeId::Filter) {
        // What only the filter estimates, beside the truth.
        for (name, leaf) in [
            ("Accelerometer bias (m/s²)", paths::ACCEL_BIAS),
            ("Gyro sensitivity error (%)", paths::GYRO_SCALE),
        ] {
            let mut contents = vec![mode_path(ModeId::Filter, leaf)];
            if truth {
                contents.push(truth_path(leaf));
            }
            nav_tabs.push(TimeSeriesView::new(name).with_contents(contents).into());
        }
        nav_tabs.push(series(
            "Filter σ (attitude °, position m)",
            &[
                paths::NAV_FILTER_ATTITUDE_SIGMA,
                paths::NAV_FILTER_POSITION_SIGMA,
            ],
        ));
        nav_tabs.push(series(
            "Aid sources: accepted / rejected, rest, disturbance",
            &[paths::NAV_FILTER_LANES],
        ));
        nav_tabs.push(series(
            "Innovations",
            &["nav/filter/aid/*/innovation", paths::NAV_FILTER_TEST_RATIO],
        ));
    }
    nav_tabs.push(series("Levelling", &["nav/levelling/**"]));
    let nav = Tabs::new(nav_tabs);
    let mut state = Vec::new();
    if truth {
        state.push(overlay("Position error (m)", paths::POSITION_ERROR, false));
    }
    state.push(overlay("Position (m)", paths::POSITION, false));
    state.push(overlay("Velocity (m/s)", paths::VELOCITY, false));
    state.push(series("Dropped records", &[paths::DROPPED]));
    let state = Tabs::new(state);
    let mut raw_tabs = Vec::new();
    if channels.ticks {
        raw_tabs.push(series("Raw ticks", &[paths::RAW_TICKS]));
    }
    raw_tabs.push(series("Accelerometers (m/s²)", &[paths::RAW_ACCEL]));
    raw_tabs.push(series("Gyros (rad/s)", &[paths::RAW_GYRO]));
    if channels.temperature {
        raw_tabs.push(series("Temperature (°C)", &[paths::RAW_TEMP]));
    }
    if channels.magnetometer {
        raw_tabs.push(series("Magnetometer (µT)", &[paths::RAW_MAG]));
    }
    let raw = Tabs::new(raw_tabs);
    let right = Vertical::new([
        nav.into(),
        state.into(),
        raw.into(),
        Tabs::new([
            TextLogView::new("Events").with_origin(paths::EVENTS).into(),
            TextLogView::new("GPS (NMEA)")
                .with_origin(paths::GPS_NMEA)
                .into(),
        ])
        .into(),
    ])
    .with_row_shares([1.3, 1.0, 1.0, 0.7]);

    // The side panels and the time panel are collapsed (the time panel to its one-line bar of
    // play controls and time): the instruments get the room. The time cursor follows the
    // newest data, so a live run shows "now" and a file opens on the whole run (scrub or play
    // from there).
    Blueprint::new(Horizontal::new([left.into(), right.into()]).with_column_shares([1.1, 1.0]))
        .with_blueprint_panel(BlueprintPanel::new().with_state(PanelState::Collapsed))
        .with_selection_panel(SelectionPanel::new().with_state(PanelState::Collapsed))
        .with_time_panel(
            TimePanel::new()
                .with_state(PanelState::Collapsed)
                .with_timeline(paths::TIMELINE)
                .with_play_state(PlayState::Following),
        )
}
