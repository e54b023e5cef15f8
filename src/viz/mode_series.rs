//! The navigation modes' time series: per mode its attitude, velocity, position, position
//! error and biases under `nav/<mode>/…`, the truth under `nav/truth/…`, and the filter's own
//! diagnostics (σ, rest and disturbance states, one innovation record per aid source). The
//! blueprint overlays the modes and the truth in one plot per quantity, so the difference a
//! mode makes is read off one view.

use super::columns::SeriesList;
use super::paths::{self, mode_path, truth_path};
use crate::attitude::EulerAngles;
use crate::nav::filter::aid::AidKind;
use crate::nav::{ModeId, NavState};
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

/// One mode's series.
struct ModeSeries {
    mode: ModeId,
    /// ±σ bands (a mode with a covariance).
    banded: bool,
    series: SeriesList,
    heading_unwrapped_deg: Option<f64>,
}

/// Every mode's series, the truth's, and the filter's diagnostics.
pub struct NavSeries {
    modes: Vec<ModeSeries>,
    truth: Option<(SeriesList, Option<f64>)>,
    filter: Option<SeriesList>,
    levelling: SeriesList,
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
            let aw = if banded { 3 } else { 1 };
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
            let bw = if banded { 9 } else { 3 };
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
                names(
                    rec,
                    &mode_path(mode, paths::ACCEL_BIAS),
                    &bias_names(&["x", "y", "z"]),
                    &bias_colors,
                )?;
                entities.push((mode_path(mode, paths::ACCEL_BIAS), 9));
            }
            list.push(ModeSeries {
                mode,
                banded,
                series: SeriesList::new(entities),
                heading_unwrapped_deg: None,
            });
        }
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
            names(
                rec,
                paths::NAV_FILTER_AT_REST,
                &s(&["at rest"]),
                &[0x40d0d0ff],
            )?;
            names(
                rec,
                paths::NAV_FILTER_MAG_DISTURBED,
                &s(&["magnetic disturbance"]),
                &[0xff4040ff],
            )?;
            names(
                rec,
                paths::NAV_FILTER_SENSOR_FAULT,
                &s(&["sensor saturated or stuck"]),
                &[0xffff40ff],
            )?;
            let mut entities = vec![
                (paths::NAV_FILTER_ATTITUDE_SIGMA.to_string(), 3),
                (paths::NAV_FILTER_POSITION_SIGMA.to_string(), 3),
                (paths::NAV_FILTER_AT_REST.to_string(), 1),
                (paths::NAV_FILTER_MAG_DISTURBED.to_string(), 1),
                (paths::NAV_FILTER_SENSOR_FAULT.to_string(), 1),
            ];
            for kind in AidKind::ALL {
                let base = format!("{}/{}", paths::NAV_FILTER_AID, kind.name());
                names(
                    rec,
                    &format!("{base}/innovation"),
                    &s(&["1", "2", "3"]),
                    &enu_rgba(ModeId::Filter)[..3],
                )?;
                names(
                    rec,
                    &format!("{base}/test_ratio"),
                    &s(&["y'S⁻¹y"]),
                    &[0xe0e0e0ff],
                )?;
                names(
                    rec,
                    &format!("{base}/accepted"),
                    &s(&["accepted (1) / rejected (0)"]),
                    &[0x40d070ff],
                )?;
                entities.push((format!("{base}/innovation"), 3));
                entities.push((format!("{base}/test_ratio"), 1));
                entities.push((format!("{base}/accepted"), 1));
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
            filter,
            levelling,
        })
    }

    /// One display frame. `hidden`: the estimates are not shown (between Null and
    /// Initialize: the gyros integrated without their offsets ramp off the scale).
    pub fn push(
        &mut self,
        t_s: f64,
        s: &NavState,
        truth: Option<(&EulerAngles, Vector3<f64>)>,
        hidden: bool,
    ) {
        let deg = |v: Vector3<f64>| [v.x.to_degrees(), v.y.to_degrees(), v.z.to_degrees()];
        for m in &mut self.modes {
            let sol = s.solution(m.mode).filter(|_| !hidden);
            let nan3 = [f64::NAN; 3];
            let Some(sol) = sol else {
                let aw = if m.banded { 3 } else { 1 };
                let bw = if m.banded { 9 } else { 3 };
                let a = vec![f64::NAN; aw];
                let b = vec![f64::NAN; bw];
                let mut rows: Vec<&[f64]> = vec![&a, &a, &a, &nan3, &nan3, &[f64::NAN; 4], &b];
                if m.banded {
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
            let aw = if m.banded { 3 } else { 1 };
            let v = sol.velocity_world_m_s;
            let p = sol.position_world_m;
            let err = match truth {
                Some((_, tp)) if s.initialized => {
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
            gb.resize(if banded { 9 } else { 3 }, f64::NAN);
            let mut ab = band(sol.accel_bias_body_m_s2, sd_a, 1.0);
            ab.resize(9, f64::NAN);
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
            }
            m.series.push(t_s, &rows);
            let _ = deg;
        }
        if let (Some((series, unwrapped)), Some((a, _))) = (self.truth.as_mut(), truth) {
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
            let flags = [
                [nan(f64::from(u8::from(d.at_rest)))],
                [nan(f64::from(u8::from(d.mag_disturbed)))],
                [nan(f64::from(u8::from(d.sensor_fault)))],
            ];
            let aid_rows: Vec<([f64; 3], [f64; 1], [f64; 1])> = d
                .aids
                .iter()
                .map(|a| {
                    (
                        a.innovation.map(nan),
                        [nan(a.test_ratio)],
                        [nan(a.status.as_plot_value())],
                    )
                })
                .collect();
            let mut rows: Vec<&[f64]> = vec![&att, &pos, &flags[0], &flags[1], &flags[2]];
            for (i, r, acc) in &aid_rows {
                rows.push(i);
                rows.push(r);
                rows.push(acc);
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
        if let Some(f) = self.filter.as_mut() {
            f.flush(rec)?;
        }
        self.levelling.flush(rec)
    }
}
