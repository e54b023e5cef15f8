//! The navigation modes' time series: per mode its attitude, velocity, position, position
//! error and biases under `nav/<mode>/…`, the truth under `nav/truth/…`, and the filter's own
//! diagnostics (σ, rest and disturbance states, one innovation record per aid source). The
//! blueprint overlays the modes and the truth in one plot per quantity, so the difference a
//! mode makes is read off one view.

use super::columns::SeriesList;
use super::paths::{self, mode_path, truth_path};
use crate::attitude::EulerAngles;
use crate::nav::filter::aid::{AID_KINDS, AidKind};
use crate::nav::{ModeId, NavState};
use crate::sample::SensorBias;
use anyhow::Result;
use nalgebra::Vector3;
use rerun::RecordingStream;

/// Line colour of each mode (its estimate), and of its ±σ band.
pub fn mode_rgba(mode: ModeId) -> u32 {
    match mode {
        ModeId::Levelling => 0xffa020ff,
        ModeId::Filter => 0x3aa0ffff,
    }
}
const FILTER_BAND_RGBA: u32 = 0x3aa0ff70;
/// The filter's timeline lanes, bottom up: states, then one per aid source (in
/// `AidKind::ALL` order).
const LANES: [(&str, usize); STATE_LANES + AID_KINDS] = [
    ("sensor saturated or stuck", 0),
    ("magnetic disturbance", 1),
    ("at rest", 2),
    ("GPS fix (within 2 s)", 3),
    ("foot in stance", 4),
    ("gravity accepted", 5),
    ("mag heading accepted", 6),
    ("zero velocity accepted", 7),
    ("zero rate accepted", 8),
    ("GPS position accepted", 9),
    ("GPS velocity accepted", 10),
    ("non-holonomic accepted", 11),
];
/// Lanes for states before the aid sources' lanes.
const STATE_LANES: usize = 5;
/// A fix older than this is no fix on the timeline, s (two epochs of a 1 Hz receiver).
const GPS_LANE_AGE_S: f64 = 2.0;
const LANE_RGBA: [u32; STATE_LANES + AID_KINDS] = [
    0xffff40ff, 0xff4040ff, 0x40d0d0ff, 0x30e0ffff, 0xe0e0e0ff, 0x40d070ff, 0xd050e0ff, 0x4090ffff,
    0xffa020ff, 0x30e0ffff, 0x80c0ffff, 0xc0a080ff,
];
pub const TRUE_RGBA: u32 = 0x40d070ff;
/// East, north, up, norm — a mode's own shade of each.
fn enu_rgba(mode: ModeId) -> [u32; 4] {
    match mode {
        ModeId::Levelling => [0xf09080ff, 0x90d890ff, 0x90b8ffff, 0xd0d0d0ff],
        ModeId::Filter => [0xd03030ff, 0x209040ff, 0x2060e0ff, 0xffffffff],
    }
}

/// `previous` moved by the shortest turn to `heading_deg`: a heading that keeps turning climbs
/// past 360° (or below −360°) instead of jumping back by a full turn.
pub fn unwrap_deg(previous: Option<f64>, heading_deg: f64) -> f64 {
    match previous {
        None => heading_deg,
        Some(p) => p + (heading_deg - p + 180.0).rem_euclid(360.0) - 180.0,
    }
}

/// Values per row of an angle: the estimate, and ±1σ for a mode with a covariance.
fn attitude_width(banded: bool) -> usize {
    if banded { 3 } else { 1 }
}

/// Values per row of a bias: x, y, z, and each ±1σ for a mode with a covariance.
fn bias_width(banded: bool) -> usize {
    if banded { 9 } else { 3 }
}

/// One mode's series.
struct ModeSeries {
    mode: ModeId,
    /// ±σ bands (a mode with a covariance).
    banded: bool,
    series: SeriesList,
    heading_unwrapped_deg: Option<f64>,
}

/// The simulator's true sensor biases as the navigation sees them: the bias now minus its mean
/// over the last Null (what the Null removed), beside the modes' estimates.
struct TruthBias {
    series: SeriesList,
    null_sum: (Vector3<f64>, Vector3<f64>, u64),
    null_mean: Option<(Vector3<f64>, Vector3<f64>)>,
    was_nulling: bool,
}

impl TruthBias {
    fn push(&mut self, t_s: f64, nulling: bool, initialized: bool, bias: Option<SensorBias>) {
        let Some(b) = bias else { return };
        if nulling {
            if !self.was_nulling {
                self.null_sum = (Vector3::zeros(), Vector3::zeros(), 0);
            }
            self.null_sum.0 += b.gyro_rad_s;
            self.null_sum.1 += b.accel_m_s2;
            self.null_sum.2 += 1;
        } else if self.was_nulling && self.null_sum.2 > 0 {
            let n = self.null_sum.2 as f64;
            self.null_mean = Some((self.null_sum.0 / n, self.null_sum.1 / n));
        }
        self.was_nulling = nulling;
        // Before and during the first Null the raw bias (degrees per second, tenths of g)
        // would stretch the plot's axis past the residuals the modes estimate: a gap until it
        // ends (a run that initialises without a Null shows the raw bias, which it then has).
        let gap = (Vector3::repeat(f64::NAN), Vector3::repeat(f64::NAN));
        let (g, a) = match self.null_mean {
            _ if nulling => gap,
            Some((g0, a0)) => (b.gyro_rad_s - g0, b.accel_m_s2 - a0),
            None if initialized => (b.gyro_rad_s, b.accel_m_s2),
            None => gap,
        };
        let g = g.map(f64::to_degrees);
        // The sensitivity errors are constants of the unit: no Null touches them.
        let scale = b.gyro_scale_error.diagonal() * 100.0;
        self.series
            .push(t_s, &[g.as_slice(), a.as_slice(), scale.as_slice()]);
    }
}

/// Every mode's series, the truth's, and the filter's diagnostics.
pub struct NavSeries {
    modes: Vec<ModeSeries>,
    truth: Option<(SeriesList, Option<f64>)>,
    truth_bias: TruthBias,
    filter: Option<SeriesList>,
    levelling: SeriesList,
    /// Time of the last GPS record plotted (each fix is plotted once).
    last_fix_t_s: Option<f64>,
}

fn names(rec: &RecordingStream, entity: &str, names: &[String], colors: &[u32]) -> Result<()> {
    rec.log_static(
        entity,
        &rerun::SeriesLines::new()
            .with_names(names.iter().cloned())
            .with_colors(colors.iter().copied()),
    )?;
    Ok(())
}

impl NavSeries {
    /// Name and colour every series (static), for the modes that run.
    pub fn new(rec: &RecordingStream, modes: &[ModeId], truth: bool) -> Result<Self> {
        let mut list = Vec::new();
        for &mode in modes {
            let banded = mode == ModeId::Filter;
            let c = mode_rgba(mode);
            let m = mode.name();
            let aw = attitude_width(banded);
            for (leaf, angle) in [
                (paths::BANK, "bank"),
                (paths::PITCH, "pitch"),
                (paths::HEADING, "heading"),
            ] {
                let (n, col) = if banded {
                    (
                        vec![
                            format!("{angle} ({m})"),
                            format!("+1σ ({m})"),
                            format!("−1σ ({m})"),
                        ],
                        vec![c, FILTER_BAND_RGBA, FILTER_BAND_RGBA],
                    )
                } else {
                    (vec![format!("{angle} ({m})")], vec![c])
                };
                names(rec, &mode_path(mode, leaf), &n, &col)?;
            }
            let enu = enu_rgba(mode);
            let axes = |labels: &[&str]| -> Vec<String> {
                labels.iter().map(|l| format!("{l} ({m})")).collect()
            };
            names(
                rec,
                &mode_path(mode, paths::VELOCITY),
                &axes(&["east", "north", "up"]),
                &enu[..3],
            )?;
            names(
                rec,
                &mode_path(mode, paths::POSITION),
                &axes(&["east", "north", "up"]),
                &enu[..3],
            )?;
            names(
                rec,
                &mode_path(mode, paths::POSITION_ERROR),
                &axes(&["east", "north", "up", "norm"]),
                &enu,
            )?;
            let bw = bias_width(banded);
            let bias_names = |axes_: &[&str]| -> Vec<String> {
                let mut v: Vec<String> = axes_.iter().map(|a| format!("{a} ({m})")).collect();
                if banded {
                    for a in axes_ {
                        v.push(format!("{a} +1σ"));
                        v.push(format!("{a} −1σ"));
                    }
                }
                v
            };
            let bias_colors: Vec<u32> = if banded {
                let mut v = enu[..3].to_vec();
                for c in &enu[..3] {
                    v.push(c & 0xffffff70);
                    v.push(c & 0xffffff70);
                }
                v
            } else {
                enu[..3].to_vec()
            };
            names(
                rec,
                &mode_path(mode, paths::GYRO_BIAS),
                &bias_names(&["x", "y", "z"]),
                &bias_colors,
            )?;
            let mut entities = vec![
                (mode_path(mode, paths::BANK), aw),
                (mode_path(mode, paths::PITCH), aw),
                (mode_path(mode, paths::HEADING), aw),
                (mode_path(mode, paths::VELOCITY), 3),
                (mode_path(mode, paths::POSITION), 3),
                (mode_path(mode, paths::POSITION_ERROR), 4),
                (mode_path(mode, paths::GYRO_BIAS), bw),
            ];
            if banded {
                // What only a mode with a covariance (the filter) estimates.
                for leaf in [paths::ACCEL_BIAS, paths::GYRO_SCALE] {
                    let path = mode_path(mode, leaf);
                    names(rec, &path, &bias_names(&["x", "y", "z"]), &bias_colors)?;
                    entities.push((path, 9));
                }
            }
            list.push(ModeSeries {
                mode,
                banded,
                series: SeriesList::new(entities),
                heading_unwrapped_deg: None,
            });
        }
        let bias_names = |axes_: &[&str]| -> Vec<String> {
            axes_.iter().map(|a| format!("{a} (true)")).collect()
        };
        let true_shades = [0x80ff80ff, 0x40c040ff, 0x208020ff];
        // The simulator's true biases and sensitivity errors, in `TruthBias::push`'s order.
        let truth_leaves = [paths::GYRO_BIAS, paths::ACCEL_BIAS, paths::GYRO_SCALE];
        if truth {
            for leaf in truth_leaves {
                names(
                    rec,
                    &truth_path(leaf),
                    &bias_names(&["x", "y", "z"]),
                    &true_shades,
                )?;
            }
        }
        let truth_bias = TruthBias {
            series: SeriesList::new(
                truth_leaves
                    .into_iter()
                    .map(|leaf| (truth_path(leaf), 3))
                    .collect(),
            ),
            null_sum: (Vector3::zeros(), Vector3::zeros(), 0),
            null_mean: None,
            was_nulling: false,
        };
        let truth = if truth {
            for (leaf, angle) in [
                (paths::BANK, "bank"),
                (paths::PITCH, "pitch"),
                (paths::HEADING, "heading"),
            ] {
                names(
                    rec,
                    &truth_path(leaf),
                    &[format!("{angle} (true)")],
                    &[TRUE_RGBA],
                )?;
            }
            Some((
                SeriesList::new(vec![
                    (truth_path(paths::BANK), 1),
                    (truth_path(paths::PITCH), 1),
                    (truth_path(paths::HEADING), 1),
                ]),
                None,
            ))
        } else {
            None
        };
        let filter = if modes.contains(&ModeId::Filter) {
            let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
            names(
                rec,
                paths::NAV_FILTER_ATTITUDE_SIGMA,
                &s(&["tilt east", "tilt north", "heading"]),
                &enu_rgba(ModeId::Filter)[..3],
            )?;
            names(
                rec,
                paths::NAV_FILTER_POSITION_SIGMA,
                &s(&["east", "north", "up"]),
                &enu_rgba(ModeId::Filter)[..3],
            )?;
            // One lane per flag, so seven 1/0 lines do not lie on top of each other: lane k
            // reads k (no) or k + 0.8 (yes), a gap where the source was not tried.
            let lanes: Vec<String> = LANES
                .iter()
                .map(|(name, k)| format!("{name} (lane {k})"))
                .collect();
            names(rec, paths::NAV_FILTER_LANES, &lanes, &LANE_RGBA)?;
            let kinds: Vec<String> = AidKind::ALL.iter().map(|k| k.name().to_string()).collect();
            names(
                rec,
                paths::NAV_FILTER_TEST_RATIO,
                &kinds,
                &LANE_RGBA[STATE_LANES..],
            )?;
            let mut entities = vec![
                (paths::NAV_FILTER_ATTITUDE_SIGMA.to_string(), 3),
                (paths::NAV_FILTER_POSITION_SIGMA.to_string(), 3),
                (paths::NAV_FILTER_LANES.to_string(), LANES.len()),
                (paths::NAV_FILTER_TEST_RATIO.to_string(), AidKind::ALL.len()),
            ];
            for kind in AidKind::ALL {
                let entity = format!("{}/{}/innovation", paths::NAV_FILTER_AID, kind.name());
                names(
                    rec,
                    &entity,
                    &s(&["1", "2", "3"]),
                    &enu_rgba(ModeId::Filter)[..3],
                )?;
                entities.push((entity, 3));
            }
            Some(SeriesList::new(entities))
        } else {
            None
        };
        let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
        names(
            rec,
            paths::NAV_LEVELLING_CORRECTION,
            &s(&["x", "y", "z"]),
            &enu_rgba(ModeId::Levelling)[..3],
        )?;
        names(
            rec,
            paths::NAV_LEVELLING_TILT,
            &s(&["tilt error"]),
            &[0xffa020ff],
        )?;
        let levelling = SeriesList::new(vec![
            (paths::NAV_LEVELLING_CORRECTION.to_string(), 3),
            (paths::NAV_LEVELLING_TILT.to_string(), 1),
        ]);
        Ok(Self {
            modes: list,
            truth,
            truth_bias,
            filter,
            levelling,
            last_fix_t_s: None,
        })
    }

    /// One display frame. `hidden`: the estimates are not shown (between Null and
    /// Initialize: the gyros integrated without their offsets ramp off the scale).
    pub fn push(
        &mut self,
        t_s: f64,
        s: &NavState,
        truth: Option<(&EulerAngles, Vector3<f64>, Option<SensorBias>)>,
        hidden: bool,
    ) {
        if let Some((_, _, bias)) = truth {
            self.truth_bias.push(t_s, s.nulling, s.initialized, bias);
        }
        let deg = |v: Vector3<f64>| [v.x.to_degrees(), v.y.to_degrees(), v.z.to_degrees()];
        for m in &mut self.modes {
            let sol = s.solution(m.mode).filter(|_| !hidden);
            let nan3 = [f64::NAN; 3];
            let Some(sol) = sol else {
                let aw = attitude_width(m.banded);
                let bw = bias_width(m.banded);
                let a = vec![f64::NAN; aw];
                let b = vec![f64::NAN; bw];
                let mut rows: Vec<&[f64]> = vec![&a, &a, &a, &nan3, &nan3, &[f64::NAN; 4], &b];
                if m.banded {
                    // The accelerometer bias and the gyros' sensitivity errors, 9 wide each.
                    rows.push(&b);
                    rows.push(&b);
                }
                m.series.push(t_s, &rows);
                continue;
            };
            let h = unwrap_deg(m.heading_unwrapped_deg, sol.angles.heading_rad.to_degrees());
            m.heading_unwrapped_deg = Some(h);
            let angles = [
                sol.angles.bank_rad.to_degrees(),
                sol.angles.pitch_rad.to_degrees(),
                h,
            ];
            // The σ of bank and pitch are the tilt σ about the body's axes; the world-frame
            // tilt σ (east, north) bound both, so the larger one is drawn for each.
            let sig = sol.sigma.map(|sg| {
                let tilt = sg
                    .attitude_world_rad
                    .x
                    .max(sg.attitude_world_rad.y)
                    .to_degrees();
                [tilt, tilt, sg.attitude_world_rad.z.to_degrees()]
            });
            let att: Vec<[f64; 3]> = (0..3)
                .map(|k| {
                    let sd = sig.map_or(f64::NAN, |v| v[k]);
                    [angles[k], angles[k] + sd, angles[k] - sd]
                })
                .collect();
            let aw = attitude_width(m.banded);
            let v = sol.velocity_world_m_s;
            let p = sol.position_world_m;
            let err = match truth {
                Some((_, tp, _)) if s.initialized => {
                    let e = p - tp;
                    [e.x, e.y, e.z, e.norm()]
                }
                _ => [f64::NAN; 4],
            };
            let band = |b: Vector3<f64>, sd: Option<Vector3<f64>>, scale: f64| -> Vec<f64> {
                let b = b * scale;
                let mut out = vec![b.x, b.y, b.z];
                if let Some(sd) = sd {
                    let sd = sd * scale;
                    for k in 0..3 {
                        out.push(b[k] + sd[k]);
                        out.push(b[k] - sd[k]);
                    }
                }
                out
            };
            let banded = m.banded;
            let sd_g = sol.sigma.map(|sg| sg.gyro_bias_body_rad_s);
            let sd_a = sol.sigma.map(|sg| sg.accel_bias_body_m_s2);
            let mut gb = band(
                sol.gyro_bias_body_rad_s,
                sd_g.filter(|_| banded),
                180.0 / std::f64::consts::PI,
            );
            gb.resize(bias_width(banded), f64::NAN);
            let mut ab = band(sol.accel_bias_body_m_s2, sd_a, 1.0);
            ab.resize(9, f64::NAN);
            let mut gs = band(
                sol.gyro_scale_error_body.diagonal(),
                sol.sigma.map(|sg| sg.gyro_scale_error_body.diagonal()),
                100.0,
            );
            gs.resize(9, f64::NAN);
            let (vv, pp) = ([v.x, v.y, v.z], [p.x, p.y, p.z]);
            let mut rows: Vec<&[f64]> = vec![
                &att[0][..aw],
                &att[1][..aw],
                &att[2][..aw],
                &vv,
                &pp,
                &err,
                &gb,
            ];
            if banded {
                rows.push(&ab);
                rows.push(&gs);
            }
            m.series.push(t_s, &rows);
        }
        if let (Some((series, unwrapped)), Some((a, _, _))) = (self.truth.as_mut(), truth) {
            let h = unwrap_deg(*unwrapped, a.heading_rad.to_degrees());
            *unwrapped = Some(h);
            series.push(
                t_s,
                &[
                    &[a.bank_rad.to_degrees()],
                    &[a.pitch_rad.to_degrees()],
                    &[h],
                ],
            );
        }
        if let (Some(series), Some(f)) = (self.filter.as_mut(), s.filter.as_ref()) {
            let on = f.initialized && !hidden;
            let nan = |v: f64| if on { v } else { f64::NAN };
            let sg = f.solution.sigma;
            let att = sg.map_or([f64::NAN; 3], |g| deg(g.attitude_world_rad).map(nan));
            let pos = sg.map_or([f64::NAN; 3], |g| {
                [
                    g.position_world_m.x,
                    g.position_world_m.y,
                    g.position_world_m.z,
                ]
                .map(nan)
            });
            let d = &f.diagnostics;
            let lane = |k: f64, yes: Option<bool>| match yes {
                Some(y) if on => k + if y { 0.8 } else { 0.0 },
                _ => f64::NAN,
            };
            let status = |a: &crate::nav::filter::aid::AidRecord| match a.status {
                crate::nav::filter::aid::AidStatus::Idle => None,
                st => Some(!st.is_rejected()),
            };
            let mut lanes = [f64::NAN; STATE_LANES + AID_KINDS];
            lanes[0] = lane(0.0, Some(d.sensor_fault));
            lanes[1] = lane(1.0, Some(d.mag_disturbed));
            lanes[2] = lane(2.0, Some(d.at_rest));
            lanes[3] = lane(3.0, d.gps_fix_age_s.map(|a| a <= GPS_LANE_AGE_S));
            lanes[4] = lane(4.0, d.at_stance);
            for (k, a) in d.aids.iter().enumerate() {
                let k = STATE_LANES + k;
                lanes[k] = lane(k as f64, status(a));
            }
            // A GPS record stays until the next fix: its innovation and ratio are plotted
            // once, in the first frame after the fix, so each fix is one point.
            let fresh = |a: &crate::nav::filter::aid::AidRecord| {
                !a.kind.per_fix() || self.last_fix_t_s.is_none_or(|t| a.t_s > t)
            };
            let shown = d.aids.map(|a| fresh(&a));
            let ratios = std::array::from_fn::<f64, AID_KINDS, _>(|k| {
                if shown[k] {
                    nan(d.aids[k].test_ratio)
                } else {
                    f64::NAN
                }
            });
            let innovations = std::array::from_fn::<[f64; 3], AID_KINDS, _>(|k| {
                if shown[k] {
                    d.aids[k].innovation.map(nan)
                } else {
                    [f64::NAN; 3]
                }
            });
            if let Some(a) = d
                .aids
                .iter()
                .find(|a| a.kind.per_fix() && shown[a.kind.index()])
            {
                self.last_fix_t_s = Some(a.t_s);
            }
            let mut rows: Vec<&[f64]> = vec![&att, &pos, &lanes, &ratios];
            for i in &innovations {
                rows.push(i);
            }
            series.push(t_s, &rows);
        }
        let lev = &s.levelling.diagnostics;
        self.levelling.push(
            t_s,
            &[
                &deg(lev.correction_body_rad_s),
                &[lev.tilt_error_rad.to_degrees()],
            ],
        );
    }

    pub fn flush(&mut self, rec: &RecordingStream) -> Result<()> {
        for m in &mut self.modes {
            m.series.flush(rec)?;
        }
        if let Some((t, _)) = self.truth.as_mut() {
            t.flush(rec)?;
        }
        self.truth_bias.series.flush(rec)?;
        if let Some(f) = self.filter.as_mut() {
            f.flush(rec)?;
        }
        self.levelling.flush(rec)
    }
}
