//! The GPS/INS read-outs of `accuracy`: the built-in car drive (`drive`: four straights round
//! a block at 36 km/h and four turns, the board on the dashboard facing forward) with a
//! u-blox-like receiver at 1 Hz and 3 m white noise per horizontal axis — the figures of the
//! issue — on the seed's board, over seeds:
//! - position, tilt and heading RMS from 10 s after Initialize to the end (no outage);
//! - an outage of 30 s in the long south straight (120–150 s): the position error 10 s and
//!   30 s into it, 95th percentile over the seeds, with and without the non-holonomic
//!   constraint;
//! - consistency: position and velocity NEES at fixed times, mean over the seeds against its
//!   95 % bounds.
//!
//! The receiver's error is white here (`correlation_s = 0`), as "3 m noise" says: a filter can
//! average white errors below their σ, but not the slow errors of a real receiver (30 s
//! correlation in the `drive` scenario file), which it follows.

use crate::board::BoardDescription;
use crate::nav::filter::FilterSettings;
use crate::nav::filter::eskf::{POS, SA, VEL};
use crate::nav::{Fed, ModeId};
use crate::sample::{Command, SourceItem};
use crate::source::Source;
use crate::source::sim::gps::GpsSettings;
use crate::source::sim::scenario::Scenario;
use anyhow::{Result, anyhow};
use nalgebra::{Matrix3, Vector3};
use std::sync::Arc;

/// The outage, s since the start: inside the south straight (112–162 s).
pub const OUTAGE_S: (f64, f64) = (120.0, 150.0);
/// Read-outs into the outage, s.
pub const OUTAGE_READ_S: [f64; 2] = [10.0, 29.9];
/// Times after Initialize of the NEES read-outs, s.
pub const NEES_AT_S: [f64; 5] = [30.0, 60.0, 90.0, 150.0, 190.0];
/// GPS noise per horizontal axis, m, and rate, Hz.
pub const GPS_NOISE_M: f64 = 3.0;
pub const GPS_RATE_HZ: f64 = 1.0;
/// The RMS read-outs start this long after Initialize (the first fixes set the position).
pub const SETTLE_S: f64 = 10.0;

/// When the scenario's Initialize comes, s (its start where it has none).
pub fn initialize_s(scenario: &Scenario) -> f64 {
    scenario
        .schedule()
        .into_iter()
        .find(|(_, c)| *c == Command::Initialize)
        .map_or(0.0, |(t_s, _)| t_s)
}

/// One drive.
#[derive(Debug, Clone)]
pub struct DriveResult {
    /// Horizontal position RMS, m: [levelling, filter].
    pub position_rms_m: [f64; 2],
    pub tilt_rms_deg: [f64; 2],
    pub heading_rms_deg: [f64; 2],
    /// The filter's horizontal position error at `OUTAGE_READ_S` into the outage, m.
    pub outage_error_m: [f64; 2],
    /// Position and velocity NEES at `NEES_AT_S`.
    pub nees_position: [f64; 5],
    pub nees_velocity: [f64; 5],
    /// At the end of the drive, each gyro's sensitivity error (E's diagonal): the estimate's
    /// error over its σ, and the error and the truth themselves (fraction).
    pub gyro_scale_sigmas: [f64; 3],
    pub gyro_scale_error: [f64; 3],
    pub gyro_scale_truth: [f64; 3],
    /// The same for the accelerometers' sensitivity errors (A's diagonal).
    pub accel_scale_sigmas: [f64; 3],
    pub accel_scale_error: [f64; 3],
    pub accel_scale_truth: [f64; 3],
}

/// The drive over one seed, with or without the outage and the non-holonomic constraint.
pub fn run(
    board: &Arc<BoardDescription>,
    seed: u64,
    outage: bool,
    nhc: bool,
) -> Result<DriveResult> {
    let mut scenario = Scenario::builtin("drive").ok_or_else(|| anyhow!("no scenario drive"))?;
    scenario.gps = Some(GpsSettings {
        rate_hz: GPS_RATE_HZ,
        noise_m: GPS_NOISE_M,
        outages_s: if outage { vec![OUTAGE_S] } else { vec![] },
        correlation_s: 0.0,
        glitches: vec![],
    });
    let mut filter = FilterSettings::from_board(board);
    filter.gps.non_holonomic = nhc;
    let (mut nav, mut source) = super::simulated(board, scenario, seed, filter);
    let mut out = DriveResult {
        position_rms_m: [f64::NAN; 2],
        tilt_rms_deg: [f64::NAN; 2],
        heading_rms_deg: [f64::NAN; 2],
        outage_error_m: [f64::NAN; 2],
        nees_position: [f64::NAN; 5],
        nees_velocity: [f64::NAN; 5],
        gyro_scale_sigmas: [f64::NAN; 3],
        gyro_scale_error: [f64::NAN; 3],
        gyro_scale_truth: [f64::NAN; 3],
        accel_scale_sigmas: [f64::NAN; 3],
        accel_scale_error: [f64::NAN; 3],
        accel_scale_truth: [f64::NAN; 3],
    };
    let mut events = Vec::new();
    let mut t_init = None;
    let mut origin: Option<Vector3<f64>> = None;
    let mut truth_world = crate::nav::frame::TruthInWorld::default();
    let (mut sum2, mut n) = ([[0.0; 2]; 3], 0u64);
    let (mut outage_next, mut nees_next) = (0, 0);
    while let Some(item) = source.next_item()? {
        let fed = nav.feed(&item, &mut events);
        events.clear();
        match (fed, item) {
            (Fed::Command(Command::Initialize), SourceItem::Command { t_s, .. }) => {
                t_init = Some(t_s);
            }
            // A copy of the state: the navigator's covariance is read below.
            (Fed::State(&state), SourceItem::Sample { reading, truth }) => {
                let (Some(t0), Some(truth)) = (t_init, truth) else {
                    continue;
                };
                let (Some(lev), Some(filt)) = (
                    state.solution(ModeId::Levelling),
                    state.solution(ModeId::Filter),
                ) else {
                    continue;
                };
                let t = reading.t_s();
                let dt = t - t0;
                // The levelling counts from where Initialize put it; the filter is in the
                // navigation's world (ENU about the first fix), where the truth is put too.
                let o = *origin.get_or_insert(truth.position_world_m);
                truth_world.follow(state.origin);
                let truth_nav = truth_world.truth(&truth);
                let err = [
                    (lev.position_world_m - (truth.position_world_m - o))
                        .xy()
                        .norm(),
                    (filt.position_world_m - truth_nav.position_world_m)
                        .xy()
                        .norm(),
                ];
                if let (Some(b), Some(sigma)) = (truth.sensor_bias, filt.sigma) {
                    // Overwritten at every sample: what is left is the end of the drive.
                    for k in 0..3 {
                        let truth_k = b.gyro_scale_error[(k, k)];
                        let err = filt.gyro_scale_error_body[(k, k)] - truth_k;
                        out.gyro_scale_error[k] = err;
                        out.gyro_scale_truth[k] = truth_k;
                        out.gyro_scale_sigmas[k] = err.abs() / sigma.gyro_scale_error_body[(k, k)];
                    }
                    let f = nav.filter().expect("the filter runs");
                    let (estimate, cov) = (f.accel_scale_error(), f.covariance());
                    for k in 0..3 {
                        let truth_k = b.accel_scale_error[(k, k)];
                        let err = estimate[(k, k)] - truth_k;
                        let i = SA + 4 * k;
                        out.accel_scale_error[k] = err;
                        out.accel_scale_truth[k] = truth_k;
                        out.accel_scale_sigmas[k] = err.abs() / cov[(i, i)].sqrt();
                    }
                }
                if outage && outage_next < 2 && t >= OUTAGE_S.0 + OUTAGE_READ_S[outage_next] {
                    out.outage_error_m[outage_next] = err[1];
                    outage_next += 1;
                }
                if dt >= SETTLE_S {
                    // The levelling's axes are the simulator's (Initialize levelled it there);
                    // the filter's are the navigation's, a few microradians apart.
                    let q = [&truth.world_from_body, &truth_nav.world_from_body];
                    for (k, s) in [lev, filt].iter().enumerate() {
                        sum2[0][k] += err[k] * err[k];
                        sum2[1][k] += s.tilt_error_rad(q[k]).to_degrees().powi(2);
                        sum2[2][k] += s.heading_error_rad(q[k]).to_degrees().powi(2);
                    }
                    n += 1;
                }
                if nees_next < NEES_AT_S.len() && dt >= NEES_AT_S[nees_next] {
                    let p = nav.filter().expect("the filter runs").covariance();
                    let nees = |start: usize, e: Vector3<f64>| {
                        let block: Matrix3<f64> = p.fixed_view::<3, 3>(start, start).into_owned();
                        block
                            .try_inverse()
                            .map_or(f64::NAN, |pi| (e.transpose() * pi * e)[(0, 0)])
                    };
                    out.nees_position[nees_next] =
                        nees(POS, filt.position_world_m - truth_nav.position_world_m);
                    out.nees_velocity[nees_next] =
                        nees(VEL, filt.velocity_world_m_s - truth_nav.velocity_world_m_s);
                    nees_next += 1;
                }
            }
            _ => {}
        }
    }
    let rms = |s: f64| (s / n.max(1) as f64).sqrt();
    out.position_rms_m = sum2[0].map(rms);
    out.tilt_rms_deg = sum2[1].map(rms);
    out.heading_rms_deg = sum2[2].map(rms);
    Ok(out)
}

/// The drive over every seed, on all cores.
pub fn over_seeds(
    board: &Arc<BoardDescription>,
    seeds: &[u64],
    outage: bool,
    nhc: bool,
) -> Result<Vec<DriveResult>> {
    crate::drift::in_parallel(seeds, |s| run(board, s, outage, nhc))
}

/// The `p`-th percentile (0–100) by the nearest rank.
pub fn percentile(mut v: Vec<f64>, p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    let rank = ((p / 100.0) * v.len() as f64).ceil() as usize;
    v[rank.clamp(1, v.len()) - 1]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_by_nearest_rank() {
        let v: Vec<f64> = (1..=20).map(f64::from).collect();
        assert_eq!(percentile(v.clone(), 95.0), 19.0);
        assert_eq!(percentile(v.clone(), 100.0), 20.0);
        assert_eq!(percentile(v, 50.0), 10.0);
    }
}
