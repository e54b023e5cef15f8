//! GPS aiding of the filter (issue 11): each fix's position and, where the receiver gives
//! it, horizontal velocity — moved to the fix's time, the antenna's lever arm taken off,
//! χ²-gated and used, or the state re-established from the fixes when the gate has refused
//! them for `GpsSettings::reacquire_s` — the outage bookkeeping (fix lost, regained), and the
//! heading from the course over ground for a start without one (from the fixes' velocity,
//! or from the course between position-only fixes on a straight).

use super::*;

/// The filter's GPS bookkeeping.
#[derive(Debug, Clone, Default)]
pub(super) struct GpsState {
    pub(super) reader: GpsReader,
    /// The position has been set from a fix since Initialize.
    pub(super) position_set: bool,
    /// Since when fixes were refused by the gate, fix after fix: [position, velocity], s.
    rejected_since_s: [Option<f64>; 2],
    /// Time of the last usable fix, s.
    pub(super) last_fix_t_s: Option<f64>,
    /// When the fix was lost, while it is (a usable fix had come before).
    lost_at_s: Option<f64>,
    refusal_reported: [bool; 4],
    /// The last fix's horizontal velocity and its time, s.
    last_velocity: Option<(f64, nalgebra::Vector2<f64>)>,
    /// The last fixes without a velocity, oldest first, for the course between them.
    recent_positions: [Option<PositionFix>; COURSE_FIXES_KEPT],
    /// This fix's chord from an earlier one, where it showed motion, to be kept with the fix
    /// (`PositionFix::motion`).
    pending_motion: Option<MotionChord>,
    /// Time of the last fix whose chord and the chord ending where it began showed the same
    /// motion.
    moving_by_fixes_t_s: Option<f64>,
}

/// A chord between two position fixes that moved beyond their noise.
#[derive(Debug, Clone, Copy)]
struct MotionChord {
    t_s: f64,
    /// The mean horizontal velocity over the chord (east, north), m/s.
    velocity_en_m_s: nalgebra::Vector2<f64>,
    /// Its variance per axis from the fixes' noise, (m/s)².
    var_m2_s2: f64,
    /// The chord's interval, s.
    dt_s: f64,
}

/// A fix without a velocity, kept for the course over ground between fixes.
#[derive(Debug, Clone, Copy)]
struct PositionFix {
    t_s: f64,
    position_world_m: Vector3<f64>,
    /// Horizontal 1 σ, m.
    sigma_m: f64,
    /// The filter's heading at the fix (only its change since matters), rad.
    heading_rad: f64,
    /// The chord that ended at this fix, where it showed motion (`Filter::motion_from_fixes`).
    motion: Option<MotionChord>,
}

impl GpsState {
    /// The filter's heading changed by `change_rad` (not by a turn of the board): the headings
    /// kept with the fixes change with it (only their changes are compared).
    pub(super) fn heading_changed(&mut self, change_rad: f64) {
        for f in self.recent_positions.iter_mut().flatten() {
            f.heading_rad = crate::attitude::wrap_pi(f.heading_rad + change_rad);
        }
    }

    /// Forget every fix (a new Initialize), keeping the reader: its time and frozen-fix checks
    /// and its counts of fixes used and refused span the whole run.
    pub(super) fn restart(&mut self) {
        *self = GpsState {
            reader: std::mem::take(&mut self.reader),
            ..GpsState::default()
        };
    }

    /// The GPS says the board moves: a fix of the last `GPS_MOVING_WITHIN_S` has a speed
    /// beyond 3σ of its velocity noise, or, for a receiver that gives positions only, moved
    /// from the fixes before it (`Filter::motion_from_fixes`).
    pub(super) fn says_moving(&self, t_s: f64) -> bool {
        let by_velocity = self.last_velocity.is_some_and(|(t, v)| {
            t_s - t <= GPS_MOVING_WITHIN_S && v.norm() > 3.0 * crate::nav::gps::VELOCITY_SIGMA_M_S
        });
        let by_positions = self
            .moving_by_fixes_t_s
            .is_some_and(|t| t_s - t <= GPS_MOVING_WITHIN_S);
        by_velocity || by_positions
    }
}

/// The interval between two position fixes whose course may give the heading, s.
const COURSE_FROM_FIXES_S: (f64, f64) = (0.2, 10.0);
/// Fixes kept for the courses between them, one per `COURSE_FIX_SPACING_S` at most: the last
/// ten seconds' at any fix rate.
const COURSE_FIXES_KEPT: usize = 21;
const COURSE_FIX_SPACING_S: f64 = 0.5;
/// The largest σ of a course between fixes that is taken for the heading, rad.
const COURSE_FROM_FIXES_MAX_SIGMA_RAD: f64 = 2.0 * std::f64::consts::PI / 180.0;
/// The most the heading may turn (by the gyros) between the two fixes of a course, rad.
const COURSE_FROM_FIXES_STRAIGHT_RAD: f64 = 1.0 * std::f64::consts::PI / 180.0;

/// The interval of a chord between position fixes that tells motion, s: from the latest kept
/// fix (one every `COURSE_FIX_SPACING_S` at most) at least half a second back — one fix back
/// at 1 Hz — and it is confirmed by the chord that ended at that fix, so that the two follow
/// one another without overlapping: a step in the fixes (a jump that lasts, or one that
/// returns) lies inside one chord only, where real motion shows in both.
const MOTION_CHORD_S: (f64, f64) = (0.5, 2.5);
/// The displacement of a chord, in σ of the two fixes' difference per axis, beyond which the
/// board moved: two still fixes lie that far apart once in 3 000 (Rayleigh, e^−8), two chords
/// in a row once in ten million.
const MOTION_CHORD_SIGMAS: f64 = 4.0;

/// Horizontal speed of the GPS-aided velocity above which the board moves, m/s: ten times
/// the fixes' velocity σ.
const AIDED_MOVING_M_S: f64 = 1.0;

/// How long a GPS velocity speaks for the board's motion, s: one and a half fixes at 1 Hz.
const GPS_MOVING_WITHIN_S: f64 = 1.5;

impl Filter {
    /// A GPS epoch: position and, where the fix has it, horizontal velocity, each gated and
    /// used, or re-established when the gate has refused the fixes for
    /// `GpsSettings::reacquire_s`. Returns the two aid records.
    ///
    /// The fix lies between the last sample and the next (the sources deliver items in time
    /// order), so the nominal state is moved to the fix's time by its velocity; the covariance
    /// is the one of the last epoch, at most one epoch (20 ms) old.
    ///
    /// `position_world_m` is where the navigation placed the fix in its world (`nav::frame`;
    /// None: the fix has no usable position).
    pub fn gps(
        &mut self,
        fix: &GpsFix,
        position_world_m: Option<Vector3<f64>>,
        events: &mut Vec<FilterEvent>,
    ) -> [AidRecord; 2] {
        let records = self.gps_epoch(fix, position_world_m, events);
        self.sigma = sigma_of(&self.p);
        records
    }

    pub(super) fn gps_epoch(
        &mut self,
        fix: &GpsFix,
        position_world_m: Option<Vector3<f64>>,
        events: &mut Vec<FilterEvent>,
    ) -> [AidRecord; 2] {
        let mut pos = AidRecord::idle(AidKind::GpsPosition, fix.t_s);
        let mut vel = AidRecord::idle(AidKind::GpsVelocity, fix.t_s);
        if !self.initialized {
            return [pos, vel];
        }
        let speed = self.translation.velocity_world_m_s.norm();
        let m = match self.gps.reader.read(fix, position_world_m, speed) {
            Ok(m) => m,
            Err(refusal) => {
                if refusal == GpsRefusal::NoFix {
                    if self.gps.last_fix_t_s.is_some() && self.gps.lost_at_s.is_none() {
                        events.push(FilterEvent::GpsLost { t_s: fix.t_s });
                        self.gps.lost_at_s = Some(fix.t_s);
                    }
                } else {
                    pos.status = AidStatus::RejectedFix;
                    vel.status = AidStatus::RejectedFix;
                    if !self.gps.refusal_reported[refusal.index()] {
                        self.gps.refusal_reported[refusal.index()] = true;
                        events.push(FilterEvent::GpsRefused(refusal));
                    }
                }
                self.keep_gps_records(pos, vel);
                return [pos, vel];
            }
        };
        if let Some(lost) = self.gps.lost_at_s.take() {
            events.push(FilterEvent::GpsRegained {
                gap_s: m.t_s - lost,
            });
        }
        self.gps.last_fix_t_s = Some(m.t_s);
        let t_now = self.previous.map_or(m.t_s, |p| p.2);
        let ahead_s = m.t_s - t_now;
        let c = self.world_from_body.to_rotation_matrix().into_inner();
        let lever_world = c * self.settings.gps.lever_arm_body_m;
        let v = self.translation.velocity_world_m_s;

        // Position.
        pos.observation = m.position_world_m.into();
        let predicted = self.translation.position_world_m + v * ahead_s + lever_world;
        let var = m.sigma_m.map(|s| s * s);
        let y = m.position_world_m - predicted;
        if self.gps.position_set && m.velocity_world_m_s.is_none() {
            self.motion_from_fixes(
                m.t_s,
                &m.position_world_m,
                m.sigma_m.x.max(m.sigma_m.y),
                events,
            );
        }
        let reset = if self.gps.position_set {
            let mut h = SMatrix::<f64, 3, N>::zeros();
            h.fixed_view_mut::<3, 3>(0, POS)
                .copy_from(&Matrix3::identity());
            // The antenna at C·l: a rotation δθ moves it by δθ × (C l) = −[C l]× δθ.
            h.fixed_view_mut::<3, 3>(0, ATT)
                .copy_from(&(-skew(&lever_world)));
            // Moving the state to the fix's time: δp(t + Δt) = δp + Δt·δv.
            h.fixed_view_mut::<3, 3>(0, VEL)
                .copy_from(&(Matrix3::identity() * ahead_s));
            let considered = self.gps_considered();
            self.try_update_considering(
                &mut pos,
                &h,
                &Matrix3::from_diagonal(&var),
                &y,
                considered,
            );
            let lasting = self.persistently_rejected(0, &pos);
            if lasting {
                events.push(FilterEvent::GpsReestablished {
                    velocity: false,
                    offset: y.norm(),
                    after_s: self.settings.gps.reacquire_s,
                });
            }
            lasting
        } else {
            // Where the board is in the GPS's world is not known before the first fix.
            pos.innovation = y.into();
            pos.variance = var.into();
            self.gps.position_set = true;
            events.push(FilterEvent::GpsPositionSet {
                sigma_m: m.sigma_m.x.max(m.sigma_m.y),
            });
            true
        };
        if reset {
            let at = self.translation.position_world_m + y;
            self.reset_block(POS, &at, &var, [true; 3]);
            pos.status = AidStatus::Reset;
        }

        if m.velocity_world_m_s.is_none() {
            self.course_from_fixes(
                m.t_s,
                &m.position_world_m,
                m.sigma_m.x.max(m.sigma_m.y),
                events,
            );
        }

        // Horizontal velocity.
        if let Some(vh) = m.velocity_world_m_s {
            self.gps.last_velocity = Some((m.t_s, vh));
            vel.observation = [vh.x, vh.y, f64::NAN];
            let var_v = crate::nav::gps::VELOCITY_SIGMA_M_S.powi(2);
            let heading_sigma = self.p[(ATT + 2, ATT + 2)].max(0.0).sqrt();
            let gs = self.settings.gps;
            let fast = vh.norm() >= gs.course_heading_min_speed_m_s;
            let course_sigma = crate::nav::gps::VELOCITY_SIGMA_M_S / vh.norm().max(1e-3);
            if fast && heading_sigma > gs.course_heading_above_sigma_rad {
                self.heading_from_course(&vh, course_sigma, events);
            }
            // The antenna moves with the board and with the turn of its lever arm, C (ω × l);
            // a rotation δθ turns that term too: −[C (ω × l)]× δθ.
            let rate_body = self.previous.map_or(Vector3::zeros(), |p| p.0);
            let lever_velocity = c * rate_body.cross(&self.settings.gps.lever_arm_body_m);
            let v = self.translation.velocity_world_m_s + lever_velocity;
            let y = nalgebra::Vector2::new(vh.x - v.x, vh.y - v.y);
            let mut h = SMatrix::<f64, 2, N>::zeros();
            h[(0, VEL)] = 1.0;
            h[(1, VEL + 1)] = 1.0;
            let turn = -skew(&lever_velocity);
            h.fixed_view_mut::<2, 3>(0, ATT)
                .copy_from(&turn.fixed_view::<2, 3>(0, 0));
            // And the gyro bias the rate is corrected by: ω = ω̃ − b, so δ(ω × l) = [l]× δb
            // (the scale states' share, [l]× δE ω, is 2 % of an already small term: left out).
            let bias = c * skew(&self.settings.gps.lever_arm_body_m);
            for b in GYRO_BIAS_PARTS {
                h.fixed_view_mut::<2, 3>(0, b)
                    .copy_from(&bias.fixed_view::<2, 3>(0, 0));
            }
            let r = nalgebra::Matrix2::identity() * var_v;
            let considered = self.gps_considered();
            self.try_update_considering(&mut vel, &h, &r, &y, considered);
            if self.persistently_rejected(1, &vel) {
                // Re-establish the horizontal velocity; the heading with it where the board
                // moves fast enough for the course to say where it points (a heading far off
                // is what keeps a velocity from fitting).
                if fast {
                    self.heading_from_course(&vh, course_sigma, events);
                }
                // East and north only: the vertical velocity stays as it is.
                self.reset_block(
                    VEL,
                    &Vector3::new(vh.x - lever_velocity.x, vh.y - lever_velocity.y, 0.0),
                    &Vector3::new(var_v, var_v, 0.0),
                    [true, true, false],
                );
                vel.status = AidStatus::Reset;
                events.push(FilterEvent::GpsReestablished {
                    velocity: true,
                    offset: y.norm(),
                    after_s: self.settings.gps.reacquire_s,
                });
            }
        }
        self.keep_gps_records(pos, vel);
        [pos, vel]
    }

    /// In a run with GPS, the GPS-aided velocity outranks the rest detector in an outage:
    /// beyond `AIDED_MOVING_M_S` horizontally the board moves (a car in a tunnel at constant
    /// speed feels neither acceleration nor rotation), and neither a zero-velocity update nor
    /// a reset applies. A car that stops in the tunnel brakes first, and the velocity follows
    /// the braking; only what the velocity drifted since the last fix (≈ 0.05 m/s per second
    /// on the seed's board) can keep a stopped car "moving" until the fixes return. The filter's
    /// σ is not used here: it grows faster than the error in an outage (cautious, measured:
    /// σ 2.5 m/s for an error of 1 m/s after 20 s), and a 3σ test ended "moving" mid-tunnel.
    /// Without GPS the rest detector decides alone, as before: an unaided velocity is no
    /// evidence.
    pub(super) fn moving_by_aided_velocity(&self) -> bool {
        self.gps.position_set && self.translation.velocity_world_m_s.xy().norm() > AIDED_MOVING_M_S
    }

    pub(super) fn keep_gps_records(&mut self, pos: AidRecord, vel: AidRecord) {
        self.diagnostics.aids[AidKind::GpsPosition.index()] = pos;
        self.diagnostics.aids[AidKind::GpsVelocity.index()] = vel;
        self.diagnostics.gps_fix_age_s = self.gps.last_fix_t_s.map(|t| pos.t_s - t);
    }

    /// Whether the gate has refused this quantity's fixes for `reacquire_s` without a break
    /// (`which`: 0 position, 1 velocity); an accepted fix ends the run.
    pub(super) fn persistently_rejected(&mut self, which: usize, rec: &AidRecord) -> bool {
        let since = &mut self.gps.rejected_since_s[which];
        if rec.status != AidStatus::RejectedGate {
            *since = None;
            return false;
        }
        let t0 = *since.get_or_insert(rec.t_s);
        if rec.t_s - t0 >= self.settings.gps.reacquire_s {
            *since = None;
            true
        } else {
            false
        }
    }

    /// Set the axes `which` of a 3-state block to `value` with variance `var`, cutting their
    /// correlations: the state is re-established from a measurement, not updated (the
    /// linearisation that would relate it to the others is not valid that far out).
    pub(super) fn reset_block(
        &mut self,
        start: usize,
        value: &Vector3<f64>,
        var: &Vector3<f64>,
        which: [bool; 3],
    ) {
        for k in 0..3 {
            if !which[k] {
                continue;
            }
            let i = start + k;
            for j in 0..N {
                self.p[(i, j)] = 0.0;
                self.p[(j, i)] = 0.0;
            }
            self.p[(i, i)] = var[k];
            let target = match start {
                POS => &mut self.translation.position_world_m,
                VEL => &mut self.translation.velocity_world_m_s,
                _ => unreachable!("only position and velocity are re-established"),
            };
            target[k] = value[k];
        }
    }

    /// The states a GPS update leaves alone: none, but while the heading is unknown the
    /// whole attitude. Its heading is then left alone by every update (`try_update_spread`),
    /// and what a wrong heading does to a moving board's velocity — tens of degrees of it
    /// turn the velocity's direction, far from the small-angle model — the updates would
    /// push into the tilt instead, the one attitude they may move: a car data set whose log
    /// began in a bend (tilt from its centripetal force 15° off, heading unknown) swung its
    /// pitch through 40° until the course gave the heading 14 s later (tilt RMS over its
    /// first 30 s 15.7°). The tilt waits for the heading; the plumb line and the
    /// zero-velocity updates still correct it.
    fn gps_considered(&self) -> &'static [usize] {
        const ATTITUDE: [usize; 3] = [ATT, ATT + 1, ATT + 2];
        if self.heading_known { &[] } else { &ATTITUDE }
    }

    /// A receiver (or a file) that gives positions only: does the board move? The rest
    /// detector cannot tell a steady acceleration from rest — a car pulling away at 1.5 m/s²
    /// reads a specific force constant in the body and 0.11 m/s² above g, under the detector's
    /// 0.02 g floor — and a receiver's velocity, which says "moving" otherwise, is not there:
    /// the zero-velocity updates then held a car that drove off at zero, its fixes ran away
    /// from the filter's position until the gate refused them, and the position resets that
    /// followed never touched the velocity (a generated data set, launch at 1.5 m/s²: 444 m
    /// off and 4.9° of tilt; at 2 m/s², just above the floor, 2 m). Here the fixes say it: the
    /// chord from an earlier fix (`MOTION_CHORD_S`) beyond `MOTION_CHORD_SIGMAS` of their
    /// noise, for two chords that follow one another, with velocities that agree (within their
    /// noise and what the board's acceleration changes between them: a fix that jumped lies in
    /// one chord, or makes two that disagree when it returns), and the GPS says "moving"
    /// (`GpsState::says_moving`) — no zero-velocity update.
    /// And where the filter's velocity then disagrees with the chord beyond what its σ, the
    /// chord's noise and the chord's lag (a mean velocity, half its interval behind an
    /// accelerating board) allow at 4σ, its covariance has stopped telling the truth: the
    /// velocity's variance is widened by the disagreement, so that the next fixes, no longer
    /// refused, correct it (an event says so).
    pub(super) fn motion_from_fixes(
        &mut self,
        t_s: f64,
        position_world_m: &Vector3<f64>,
        sigma_m: f64,
        events: &mut Vec<FilterEvent>,
    ) {
        // Newest first: the latest kept fix far enough back.
        let base = self
            .gps
            .recent_positions
            .iter()
            .rev()
            .flatten()
            .find(|f| t_s - f.t_s >= MOTION_CHORD_S.0)
            .filter(|f| t_s - f.t_s <= MOTION_CHORD_S.1)
            .copied();
        let chord = base.and_then(|f| {
            let dt_s = t_s - f.t_s;
            let d = (position_world_m - f.position_world_m).xy();
            let var_m2 = sigma_m.powi(2) + f.sigma_m.powi(2);
            (d.norm() > MOTION_CHORD_SIGMAS * var_m2.sqrt()).then(|| MotionChord {
                t_s,
                velocity_en_m_s: d / dt_s,
                var_m2_s2: var_m2 / (dt_s * dt_s),
                dt_s,
            })
        });
        self.gps.pending_motion = chord;
        let Some(chord) = chord else {
            return;
        };
        let accel_m_s2 = self.previous.map_or(0.0, |(_, a, _)| a.xy().norm());
        // The chord that ended where this one begins.
        let Some(previous) = base.and_then(|f| f.motion).filter(|p| {
            let change = (chord.velocity_en_m_s - p.velocity_en_m_s).norm_squared();
            change
                <= MOTION_CHORD_SIGMAS.powi(2) * 2.0 * (chord.var_m2_s2 + p.var_m2_s2)
                    + (accel_m_s2 * (chord.t_s - p.t_s)).powi(2)
        }) else {
            return;
        };
        self.gps.moving_by_fixes_t_s = Some(t_s);
        let v = self.translation.velocity_world_m_s.xy();
        let diff = v - chord.velocity_en_m_s;
        let lag_m_s = accel_m_s2 * chord.dt_s / 2.0;
        let own_var = self.p[(VEL, VEL)] + self.p[(VEL + 1, VEL + 1)];
        let allowed =
            MOTION_CHORD_SIGMAS.powi(2) * (own_var + 2.0 * (chord.var_m2_s2 + lag_m_s.powi(2)));
        if diff.norm_squared() > allowed {
            // Added to the diagonal: the covariance stays symmetric and positive definite.
            // The position ran off with that velocity for at least the two chords' span (a
            // car cruising when its log began, held at its start by the rest detector's
            // zero-velocity updates until the chords spoke: 20 m at 10 m/s over their 2 s),
            // so its variance is widened by as much, and this fix is not refused for it.
            let span_s = chord.dt_s + previous.dt_s;
            for k in 0..2 {
                self.p[(VEL + k, VEL + k)] += diff[k].powi(2) + chord.var_m2_s2 + lag_m_s.powi(2);
                self.p[(POS + k, POS + k)] += (diff[k] * span_s).powi(2);
            }
            self.sigma = sigma_of(&self.p);
            events.push(FilterEvent::VelocityWidened {
                fixes_m_s: chord.velocity_en_m_s.norm(),
                velocity_m_s: v.norm(),
                sigma_m_s: (self.p[(VEL, VEL)] + self.p[(VEL + 1, VEL + 1)]).sqrt(),
            });
        }
    }

    /// A receiver (or a file) that gives positions only: the course over ground from an earlier
    /// fix to this one, for a heading nothing else gave (unknown, or σ above
    /// `course_heading_above_sigma_rad`). Taken only where it is good enough to end the search
    /// — √(σ₁² + σ₂²)/|Δp| ≤ `COURSE_FROM_FIXES_MAX_SIGMA_RAD`, which with the 3° the course
    /// adds leaves the heading σ below the 5° that asks for a course, so it is taken once, not
    /// at every fix — over `COURSE_FROM_FIXES_S` while the gyros saw the heading keep within
    /// `COURSE_FROM_FIXES_STRAIGHT_RAD`: a chord's direction is the heading only on a straight
    /// line (a car turning at 15 °/s points 15° away from the chord of the last two seconds).
    /// The longest such chord is taken: RTK's centimetres give a course at walking pace within
    /// a second, 0.5 m fixes at 10 m/s within 4 s, 2 m fixes at 15 m/s within 10 s of a
    /// straight road, worse fixes hardly (their receivers send a velocity, used instead).
    pub(super) fn course_from_fixes(
        &mut self,
        t_s: f64,
        position_world_m: &Vector3<f64>,
        sigma_m: f64,
        events: &mut Vec<FilterEvent>,
    ) {
        let mut heading_rad =
            crate::attitude::EulerAngles::from_quaternion(&self.world_from_body).heading_rad;
        let heading_sigma = self.p[(ATT + 2, ATT + 2)].max(0.0).sqrt();
        let gs = self.settings.gps;
        let wanted = !self.heading_known || heading_sigma > gs.course_heading_above_sigma_rad;
        let chord = wanted
            .then(|| {
                self.gps.recent_positions.iter().flatten().find_map(|f| {
                    let dt = t_s - f.t_s;
                    let d = (position_world_m - f.position_world_m).xy();
                    let course_sigma =
                        (sigma_m.powi(2) + f.sigma_m.powi(2)).sqrt() / d.norm().max(1e-9);
                    ((COURSE_FROM_FIXES_S.0..=COURSE_FROM_FIXES_S.1).contains(&dt)
                        && d.norm() / dt >= gs.course_heading_min_speed_m_s
                        && course_sigma <= COURSE_FROM_FIXES_MAX_SIGMA_RAD
                        && crate::attitude::wrap_pi(heading_rad - f.heading_rad).abs()
                            <= COURSE_FROM_FIXES_STRAIGHT_RAD)
                        .then_some((*f, dt, d, course_sigma))
                })
            })
            .flatten();
        if let Some((f, dt, d, course_sigma)) = chord {
            let was_known = self.heading_known;
            let v_en = d / dt;
            self.heading_from_course(&v_en, course_sigma, events);
            // The fix is kept with the heading as the course left it.
            heading_rad =
                crate::attitude::EulerAngles::from_quaternion(&self.world_from_body).heading_rad;
            if !was_known {
                // The velocity was integrated along a heading nobody knew, and the fixes only
                // held it loosely: take the chord's instead, which lags the board by half the
                // interval's velocity change.
                let accel_m_s2 = self.previous.map_or(0.0, |(_, a, _)| a.xy().norm());
                let lag_m_s = accel_m_s2 * dt / 2.0;
                let var = (sigma_m.powi(2) + f.sigma_m.powi(2)) / (dt * dt) + lag_m_s.powi(2);
                self.reset_block(
                    VEL,
                    &Vector3::new(v_en.x, v_en.y, self.translation.velocity_world_m_s.z),
                    &Vector3::new(var, var, 0.0),
                    [true, true, false],
                );
            }
        }
        // Oldest first: the longest chord is tried first.
        let recent = &mut self.gps.recent_positions;
        if recent[recent.len() - 1].is_some_and(|f| t_s - f.t_s < COURSE_FIX_SPACING_S) {
            return;
        }
        recent.rotate_left(1);
        recent[recent.len() - 1] = Some(PositionFix {
            t_s,
            position_world_m: *position_world_m,
            sigma_m,
            heading_rad,
            motion: self.gps.pending_motion.take(),
        });
    }

    /// Turn the attitude about the world's up so that the long axis (body y) points along the
    /// course over ground `v_en` (east, north): what a board carried or mounted facing the
    /// way it moves shows of its heading. The heading's correlations are cut and its σ set.
    pub(super) fn heading_from_course(
        &mut self,
        v_en: &nalgebra::Vector2<f64>,
        course_sigma_rad: f64,
        events: &mut Vec<FilterEvent>,
    ) {
        let long_axis = self.world_from_body * Vector3::y();
        if long_axis.xy().norm() < 0.5 {
            // Pointing up or down: the course says nothing of where the long axis points.
            return;
        }
        let heading = long_axis.x.atan2(long_axis.y);
        let course = v_en.x.atan2(v_en.y);
        let correction = crate::attitude::wrap_pi(course - heading);
        // A heading (clockwise from north) grows by a turn about −up.
        self.turn_about_up(
            -correction,
            course_sigma_rad.powi(2) + self.settings.gps.course_heading_sigma_rad.powi(2),
        );
        events.push(FilterEvent::HeadingFromCourse {
            correction_deg: correction.to_degrees(),
        });
    }
}
