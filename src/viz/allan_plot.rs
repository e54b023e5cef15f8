//! The log–log Allan curves of `allan --save FILE.rrd`, as a person reads a datasheet's plot.
//!
//! Rerun's time-series plots have no logarithmic axes (0.36), so each sensor's plot is drawn
//! in a 2D view, in decades: x = log10(τ / s), y = log10(deviation) in the datasheet's unit
//! (°/h for the gyros, µg for the accelerometers), one decade the same length on both axes so
//! the slopes read as they are (−½ white noise, 0 flicker, +½ rate random walk). The frame,
//! a grid line per decade (fainter ones at 2…9), the decade numbers and the axis titles are
//! drawn too — the frame also holds the view's automatic zoom on the plot. Per channel: the
//! measured curve (x red, y green, z blue, a dot per τ) and its three fitted lines dashed in
//! a paler shade, clipped to the frame. A text view beside holds the printed table.
//!
//! Everything is static (no timeline): one analysis, one picture.

use super::sink::{OpenRecording, SinkTarget};
use crate::allan::units::Sensor;
use crate::allan::{Analysis, ChannelAllan};
use anyhow::Result;
use rerun::RecordingStream;
use rerun::blueprint::components::PanelState;
use rerun::blueprint::{
    Blueprint, BlueprintPanel, Horizontal, SelectionPanel, Spatial2DView, TextDocumentView,
    TimePanel, Vertical,
};

/// The entity root of each plot and of the table.
pub const GYRO_PLOT: &str = "allan/gyro";
pub const ACCEL_PLOT: &str = "allan/accel";
pub const TABLE: &str = "allan/table";

/// A plot's frame in decades: x from `x0` to `x1` (log10 s), y from `y0` to `y1` (log10 of the
/// unit), integers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    pub x0: i32,
    pub x1: i32,
    pub y0: i32,
    pub y1: i32,
}

impl Frame {
    /// The decades that hold every point given (τ s, value), at least one decade each way.
    pub fn around(points: impl IntoIterator<Item = (f64, f64)>) -> Option<Self> {
        let mut b = [
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        for (tau, v) in points {
            if !(tau > 0.0 && v > 0.0 && tau.is_finite() && v.is_finite()) {
                continue;
            }
            let (x, y) = (tau.log10(), v.log10());
            b = [b[0].min(x), b[1].max(x), b[2].min(y), b[3].max(y)];
        }
        if !b.iter().all(|v| v.is_finite()) {
            return None;
        }
        // A hair inside a decade line counts as on it (rounding of 10^k).
        let lo = |v: f64| (v + 1e-9).floor() as i32;
        let hi = |v: f64| (v - 1e-9).ceil() as i32;
        let (x0, y0) = (lo(b[0]), lo(b[2]));
        Some(Self {
            x0,
            x1: hi(b[1]).max(x0 + 1),
            y0,
            y1: hi(b[3]).max(y0 + 1),
        })
    }

    /// The view's point of (τ s, value): decades, y up on screen (Rerun's 2D y points down).
    pub fn at(&self, tau_s: f64, value: f64) -> [f32; 2] {
        plot_point(tau_s.log10(), value.log10())
    }

    /// The part of the line log10(v) = a + slope·log10(τ) inside the frame, as its two ends in
    /// decades, if any.
    pub fn clip_line(&self, a: f64, slope: f64) -> Option<([f64; 2], [f64; 2])> {
        let (mut xa, mut xb) = (f64::from(self.x0), f64::from(self.x1));
        let (y0, y1) = (f64::from(self.y0), f64::from(self.y1));
        if slope == 0.0 {
            if !(y0..=y1).contains(&a) {
                return None;
            }
        } else {
            let (ta, tb) = ((y0 - a) / slope, (y1 - a) / slope);
            xa = xa.max(ta.min(tb));
            xb = xb.min(ta.max(tb));
            if xa >= xb {
                return None;
            }
        }
        Some(([xa, a + slope * xa], [xb, a + slope * xb]))
    }
}

/// A point in decades → the view's coordinates (y flipped).
fn plot_point(x: f64, y: f64) -> [f32; 2] {
    [x as f32, -y as f32]
}

/// The dashes of a straight segment in decades: `dash` long, `gap` apart.
pub fn dashes(from: [f64; 2], to: [f64; 2], dash: f64, gap: f64) -> Vec<[[f32; 2]; 2]> {
    let (dx, dy) = (to[0] - from[0], to[1] - from[1]);
    let length = dx.hypot(dy);
    if length.is_nan() || length <= 0.0 {
        return Vec::new();
    }
    let mut out = Vec::new();
    let mut s = 0.0;
    while s < length {
        let e = (s + dash).min(length);
        let p = |u: f64| plot_point(from[0] + dx * u / length, from[1] + dy * u / length);
        out.push([p(s), p(e)]);
        s += dash + gap;
    }
    out
}

/// A decade's number: 0.001 … 10000 written out, else 1e-5 and the like.
pub fn decade_label(k: i32) -> String {
    match k {
        -3..=-1 => format!("{:.*}", (-k) as usize, 10f64.powi(k)),
        0..=4 => format!("{}", 10i64.pow(k as u32)),
        _ => format!("1e{k}"),
    }
}

/// Channel colours: x red, y green, z blue (as every plot of the program), and their pale
/// shades for the fitted lines.
fn channel_rgba(c: &ChannelAllan) -> (u32, u32) {
    match c.channel.name().as_bytes().get(1) {
        Some(b'x') => (0xff5050ff, 0xff9090c0),
        Some(b'y') => (0x50d050ff, 0x90e090c0),
        _ => (0x5090ffff, 0x90b8ffc0),
    }
}

const FRAME_RGBA: u32 = 0xc8c8c8ff;
const GRID_RGBA: u32 = 0x80808070;
const MINOR_GRID_RGBA: u32 = 0x80808030;
const TEXT_RGBA: u32 = 0xe0e0e0ff;
/// The key's sample of a fitted line: the channels' pale shades, in grey.
const FITTED_KEY_RGBA: u32 = 0xc0c0c0c0;

fn ui(points: f32) -> rerun::Radius {
    rerun::Radius::new_ui_points(points)
}

/// Labels at points in decades: a Points2D of dots too small to see, labels shown.
fn log_labels(
    rec: &RecordingStream,
    entity: &str,
    labels: &[([f64; 2], String, u32)],
) -> Result<()> {
    rec.log_static(
        entity,
        &rerun::Points2D::new(labels.iter().map(|(p, _, _)| plot_point(p[0], p[1])))
            .with_labels(labels.iter().map(|(_, t, _)| t.clone()))
            .with_colors(labels.iter().map(|&(_, _, c)| c))
            // Scene units: a radius in UI points widens the view's automatic zoom.
            .with_radii([0.001])
            .with_show_labels(true),
    )?;
    Ok(())
}

/// One sensor's plot: frame, grid, numbers, titles, curves and fitted lines.
fn log_plot(
    rec: &RecordingStream,
    root: &str,
    sensor: Sensor,
    channels: &[&ChannelAllan],
) -> Result<()> {
    let display = |v: f64| sensor.level(v);
    // The frame holds the measured curves; the fitted lines are clipped to it.
    let Some(frame) = Frame::around(
        channels
            .iter()
            .flat_map(|c| c.curve.iter().map(move |p| (p.tau_s, display(p.adev())))),
    ) else {
        return Ok(());
    };
    let (x0, x1, y0, y1) = (
        f64::from(frame.x0),
        f64::from(frame.x1),
        f64::from(frame.y0),
        f64::from(frame.y1),
    );
    let corner = |x: f64, y: f64| plot_point(x, y);
    rec.log_static(
        format!("{root}/frame"),
        &rerun::LineStrips2D::new([[
            corner(x0, y0),
            corner(x1, y0),
            corner(x1, y1),
            corner(x0, y1),
            corner(x0, y0),
        ]])
        .with_colors([FRAME_RGBA])
        .with_radii([ui(1.0)])
        .with_draw_order(10.0),
    )?;
    let mut major = Vec::new();
    let mut minor = Vec::new();
    for k in frame.x0..frame.x1 {
        for j in 1..10 {
            let x = f64::from(k) + f64::from(j).log10();
            let line = [corner(x, y0), corner(x, y1)];
            if j == 1 {
                major.push(line)
            } else {
                minor.push(line)
            }
        }
    }
    for k in frame.y0..frame.y1 {
        for j in 1..10 {
            let y = f64::from(k) + f64::from(j).log10();
            let line = [corner(x0, y), corner(x1, y)];
            if j == 1 {
                major.push(line)
            } else {
                minor.push(line)
            }
        }
    }
    rec.log_static(
        format!("{root}/grid/decades"),
        &rerun::LineStrips2D::new(major)
            .with_colors([GRID_RGBA])
            .with_radii([ui(0.75)])
            .with_draw_order(11.0),
    )?;
    rec.log_static(
        format!("{root}/grid/minor"),
        &rerun::LineStrips2D::new(minor)
            .with_colors([MINOR_GRID_RGBA])
            .with_radii([ui(0.5)])
            .with_draw_order(11.0),
    )?;
    // Numbers under and left of the frame (with the unit), the axis title, the key above.
    let unit = sensor.level_unit();
    let mut text: Vec<([f64; 2], String, u32)> = Vec::new();
    for k in frame.x0..=frame.x1 {
        text.push(([f64::from(k), y0 - 0.12], decade_label(k), TEXT_RGBA));
    }
    for k in frame.y0..=frame.y1 {
        text.push((
            [x0 - 0.3, f64::from(k)],
            format!("{} {unit}", decade_label(k)),
            TEXT_RGBA,
        ));
    }
    text.push((
        [0.5 * (x0 + x1), y0 - 0.32],
        "averaging time τ (s)".into(),
        TEXT_RGBA,
    ));
    text.push((
        [0.5 * (x0 + x1), y1 + 0.2],
        "solid: measured (a dot per τ)   dashed: fitted N (slope −½), B (flat), K (+½)   \
         thin: the whole fit"
            .into(),
        TEXT_RGBA,
    ));
    log_labels(rec, &format!("{root}/axes"), &text)?;
    // An invisible bezel round the plot and its labels holds the view's automatic zoom on
    // them (labels are drawn at a fixed screen size, so the zoom does not count them; and
    // points with a radius in UI points widened it threefold, a line strip does not).
    let (bl, br, bt, bb) = (x0 - 0.8, x1 + 1.0, y1 + 0.35, y0 - 0.45);
    rec.log_static(
        format!("{root}/bezel"),
        &rerun::LineStrips2D::new([[
            corner(bl, bb),
            corner(br, bb),
            corner(br, bt),
            corner(bl, bt),
            corner(bl, bb),
        ]])
        .with_colors([0x00000000u32])
        .with_radii([ui(0.5)]),
    )?;

    // The legend, right of the frame: a line sample and the channel's figures.
    let mut legend = Vec::new();
    for (i, c) in channels.iter().enumerate() {
        let (rgba, pale) = channel_rgba(c);
        let name = c.channel.name();
        let entity = format!("{root}/{name}");
        let curve: Vec<[f32; 2]> = c
            .curve
            .iter()
            .map(|p| frame.at(p.tau_s, display(p.adev())))
            .collect();
        rec.log_static(
            format!("{entity}/measured"),
            &rerun::LineStrips2D::new([curve.clone()])
                .with_colors([rgba])
                .with_radii([ui(1.5)])
                .with_draw_order(30.0),
        )?;
        rec.log_static(
            format!("{entity}/points"),
            &rerun::Points2D::new(curve)
                .with_colors([rgba])
                .with_radii([ui(2.5)])
                .with_draw_order(31.0),
        )?;
        // The fitted asymptotes in decades: log10 of N/√τ, 0.664·B and K·√(τ/3).
        let f = &c.fit;
        let mut fitted = Vec::new();
        let lines = [
            (f.white_n, -0.5, 1.0),
            (f.bias_instability_b, 0.0, crate::allan::fit::FLOOR_PER_B),
            (f.random_walk_k, 0.5, (1.0f64 / 3.0).sqrt()),
        ];
        for (k, (coefficient, slope, factor)) in lines.into_iter().enumerate() {
            // No floor line where the curve still falls at its end: B is only a bound there.
            let bound_only = k == 1 && f.floor_at_end;
            if coefficient.is_nan() || coefficient <= 0.0 || bound_only {
                continue;
            }
            let a = display(coefficient * factor).log10();
            if let Some((p, q)) = frame.clip_line(a, slope) {
                fitted.extend(dashes(p, q, 0.08, 0.05));
            }
        }
        // The whole fitted curve, thin, over the τ fitted.
        let (first, last) = f.tau_range_s;
        let steps = ((last / first).log10() * 20.0).ceil().max(1.0) as usize;
        let model: Vec<[f32; 2]> = (0..=steps)
            .map(|k| {
                let tau = first * (last / first).powf(k as f64 / steps as f64);
                frame.at(tau, display(f.avar(tau).sqrt()))
            })
            .collect();
        rec.log_static(
            format!("{entity}/fitted_curve"),
            &rerun::LineStrips2D::new([model])
                .with_colors([pale])
                .with_radii([ui(0.75)])
                .with_draw_order(21.0),
        )?;
        rec.log_static(
            format!("{entity}/fitted"),
            &rerun::LineStrips2D::new(fitted)
                .with_colors([pale])
                .with_radii([ui(1.0)])
                .with_draw_order(20.0),
        )?;
        let y = y1 - 0.2 - 0.25 * i as f64;
        rec.log_static(
            format!("{root}/legend/{name}"),
            &rerun::LineStrips2D::new([[plot_point(x1 + 0.1, y), plot_point(x1 + 0.4, y)]])
                .with_colors([rgba])
                .with_radii([ui(1.5)]),
        )?;
        // A label is drawn just under its anchor: lifted a little to sit beside its sample.
        legend.push(([x1 + 0.6, y + 0.06], name.to_string(), rgba));
        if i + 1 == channels.len() {
            let y = y - 0.25;
            rec.log_static(
                format!("{root}/legend/fitted"),
                &rerun::LineStrips2D::new(dashes([x1 + 0.1, y], [x1 + 0.4, y], 0.08, 0.05))
                    .with_colors([FITTED_KEY_RGBA])
                    .with_radii([ui(1.0)]),
            )?;
            legend.push(([x1 + 0.7, y + 0.06], "fitted".into(), TEXT_RGBA));
        }
    }
    log_labels(rec, &format!("{root}/legend/text"), &legend)?;
    Ok(())
}

/// The layout: the two plots one above the other, the table beside.
fn blueprint() -> Blueprint {
    let plots = Vertical::new([
        Spatial2DView::new("Gyros: Allan deviation (°/h) vs τ (s), log–log")
            .with_origin(GYRO_PLOT)
            .into(),
        Spatial2DView::new("Accelerometers: Allan deviation (µg) vs τ (s), log–log")
            .with_origin(ACCEL_PLOT)
            .into(),
    ]);
    Blueprint::new(
        Horizontal::new([
            plots.into(),
            TextDocumentView::new("Fitted figures")
                .with_origin(TABLE)
                .into(),
        ])
        .with_column_shares([1.7, 1.0]),
    )
    .with_blueprint_panel(BlueprintPanel::new().with_state(PanelState::Collapsed))
    .with_selection_panel(SelectionPanel::new().with_state(PanelState::Collapsed))
    .with_time_panel(TimePanel::new().with_state(PanelState::Collapsed))
}

/// Log the analysis to an open recording stream.
pub fn log(rec: &RecordingStream, analysis: &Analysis) -> Result<()> {
    for (root, sensor) in [
        (GYRO_PLOT, Sensor::Gyro),
        (ACCEL_PLOT, Sensor::Accelerometer),
    ] {
        let channels: Vec<&ChannelAllan> = analysis
            .channels
            .iter()
            .filter(|c| c.sensor == sensor)
            .collect();
        log_plot(rec, root, sensor, &channels)?;
    }
    let table = crate::allan::report::lines(analysis).join("\n");
    rec.log_static(
        TABLE,
        &rerun::TextDocument::from_markdown(format!("```text\n{table}\n```")),
    )?;
    Ok(())
}

/// Write the analysis to a recording (a file target from `sink::resolve`).
pub fn save(analysis: &Analysis, target: SinkTarget) -> Result<()> {
    let open = super::sink::open(target, blueprint())?;
    // The blueprint goes out on the stream's command channel, the data through its batcher:
    // logged at once, the plot's chunks reached the file before the blueprint's, and the
    // viewer, seeing data first, laid out its own views and kept them (the default blueprint
    // only applies where none is active yet). Flushing first puts the blueprint in front.
    open.rec.flush_blocking()?;
    let logged = log(&open.rec, analysis);
    match logged {
        Ok(()) => OpenRecording::close(open),
        Err(e) => {
            open.abandon();
            Err(e)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_frame_spans_whole_decades() {
        let f = Frame::around([(0.002, 3000.0), (262.0, 140.0), (1.0, 150.0)]).unwrap();
        assert_eq!(
            f,
            Frame {
                x0: -3,
                x1: 3,
                y0: 2,
                y1: 4
            }
        );
        // A value on a decade line does not open another decade.
        let f = Frame::around([(0.01, 100.0), (10.0, 1000.0)]).unwrap();
        assert_eq!(
            f,
            Frame {
                x0: -2,
                x1: 1,
                y0: 2,
                y1: 3
            }
        );
        assert!(Frame::around([(0.0, 1.0), (1.0, f64::NAN)]).is_none());
        // y up on screen: a larger deviation is further up (more negative in Rerun's y-down).
        assert!(f.at(1.0, 500.0)[1] < f.at(1.0, 200.0)[1]);
    }

    #[test]
    fn fitted_lines_are_clipped_to_the_frame() {
        let f = Frame {
            x0: -3,
            x1: 3,
            y0: 2,
            y1: 4,
        };
        // Slope −½ through log10 = 3 at τ = 1 s: leaves the top at x = −2, the bottom at x = 2.
        let (p, q) = f.clip_line(3.0, -0.5).unwrap();
        assert!(
            (p[0] + 2.0).abs() < 1e-12 && (p[1] - 4.0).abs() < 1e-12,
            "{p:?}"
        );
        assert!(
            (q[0] - 2.0).abs() < 1e-12 && (q[1] - 2.0).abs() < 1e-12,
            "{q:?}"
        );
        // A flat line below the frame is not drawn; one inside spans it.
        assert!(f.clip_line(1.5, 0.0).is_none());
        assert_eq!(f.clip_line(2.5, 0.0), Some(([-3.0, 2.5], [3.0, 2.5])));
        // Dashes cover the segment, none longer than a dash.
        let d = dashes([0.0, 0.0], [1.0, 0.0], 0.08, 0.05);
        assert_eq!(d.len(), 8);
        assert!(d.iter().all(|s| (s[1][0] - s[0][0]) <= 0.08 + 1e-6));
    }

    /// A small analysis (white noise and a walk on every channel, no board).
    fn analysis() -> Analysis {
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(4);
        let n = 20_000;
        let mut v = || -> nalgebra::Vector3<f64> {
            nalgebra::Vector3::from_fn(|_, _| StandardNormal.sample(&mut rng))
        };
        let accel: Vec<_> = (0..n).map(|_| v() * 0.01).collect();
        let gyro: Vec<_> = (0..n).map(|_| v() * 0.001).collect();
        let s = crate::series::Series::from_motion("test", 100.0, accel, gyro);
        let settings = crate::allan::AllanSettings::default();
        let sizes = crate::allan::checks::cluster_sizes(&s, 0.01, None, &settings).unwrap();
        crate::allan::analyse(&s, 0.01, &sizes, settings).unwrap()
    }

    #[test]
    fn the_file_opens_with_its_layout_and_both_plots() {
        use re_log_encoding::DecoderApp;
        use rerun::log::{Chunk, LogMsg};
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("allan.rrd");
        save(&analysis(), SinkTarget::Save(path.clone())).unwrap();
        let file = std::io::BufReader::new(std::fs::File::open(&path).unwrap());
        let (mut blueprint_chunks, mut first_data_after) = (0, None);
        let mut entities = std::collections::BTreeSet::new();
        let mut labels = Vec::new();
        let label_id = rerun::Points2D::descriptor_labels().component;
        for msg in DecoderApp::decode_lazy(file) {
            let LogMsg::ArrowMsg(store, arrow) = msg.unwrap() else {
                continue;
            };
            if store.kind() == rerun::StoreKind::Blueprint {
                blueprint_chunks += 1;
                continue;
            }
            let chunk = Chunk::from_arrow_msg(&arrow).unwrap();
            let entity = chunk.entity_path().to_string();
            if entity.starts_with("/allan") {
                first_data_after.get_or_insert(blueprint_chunks);
            }
            labels.extend(
                chunk
                    .iter_slices::<String>(label_id)
                    .flat_map(|v| v.into_iter().map(|s| s.to_string())),
            );
            entities.insert(entity);
        }
        // The whole blueprint is in front of the plot, so the viewer lays it out as designed
        // (data first and the viewer's own layout wins). Without the flush in `save` the
        // order is a race, which this process happened to win and the command line lost.
        assert!(blueprint_chunks > 5);
        assert_eq!(first_data_after, Some(blueprint_chunks));
        for e in [
            "/allan/gyro/wx/measured",
            "/allan/gyro/wz/fitted",
            "/allan/accel/ay/fitted_curve",
            "/allan/accel/grid/decades",
            "/allan/table",
        ] {
            assert!(entities.contains(e), "{e} missing: {entities:?}");
        }
        for l in [
            "averaging time τ (s)",
            "wx",
            "az",
            "fitted",
            "1000 µg",
            "100 °/h",
            "0.1",
        ] {
            assert!(
                labels.iter().any(|x| x == l),
                "label {l:?} missing: {labels:?}"
            );
        }
    }

    #[test]
    fn decade_numbers_read_as_numbers() {
        let labels: Vec<String> = (-3..=4).map(decade_label).collect();
        assert_eq!(
            labels,
            ["0.001", "0.01", "0.1", "1", "10", "100", "1000", "10000"]
        );
        assert_eq!(decade_label(5), "1e5");
        assert_eq!(decade_label(-4), "1e-4");
    }
}
