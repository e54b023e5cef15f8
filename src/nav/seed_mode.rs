//! The seed's navigation (Espresso, §5.3.2 and §6): the gyros integrated to an attitude
//! (quaternion, or the seed's Euler angles), pulled to the plumb line by the gravity
//! levelling while Feedback is on, and the specific force integrated twice. With Feedback off
//! it is the free inertial solution. Velocity and position start at Initialize, from rest at
//! the origin and level (seed §6.4).

use super::levelling::{Levelling, LevellingDiagnostics, LevellingSettings};
use super::solution::Solution;
use super::strapdown::{self, Translation};
use super::{Mechanisation, NavEvent};
use crate::attitude::EulerAngles;
use crate::sample::SiSample;
use nalgebra::{UnitQuaternion, Vector3};

/// What the levelling mode adds to its solution.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LevellingState {
    pub solution: Solution,
    pub diagnostics: LevellingDiagnostics,
    pub feedback_on: bool,
}

pub struct LevellingMode {
    mechanisation: Mechanisation,
    levelling: Levelling,
    feedback_on: bool,
    initialized: bool,
    world_from_body: UnitQuaternion<f64>,
    euler: EulerAngles,
    euler_singular: bool,
    translation: Translation,
    /// Previous record's corrected rate, world acceleration and time (the interval's start).
    previous: Option<(Vector3<f64>, Vector3<f64>, f64)>,
}

impl LevellingMode {
    pub fn new(mechanisation: Mechanisation, settings: LevellingSettings, feedback: bool) -> Self {
        Self {
            mechanisation,
            levelling: Levelling::new(settings),
            feedback_on: feedback,
            initialized: false,
            world_from_body: UnitQuaternion::identity(),
            euler: EulerAngles::default(),
            euler_singular: false,
            translation: Translation::default(),
            previous: None,
        }
    }

    pub fn feedback_on(&self) -> bool {
        self.feedback_on
    }

    pub fn set_feedback(&mut self, on: bool) {
        self.feedback_on = on;
    }

    /// The board stands still and level, y is north (seed §6.4).
    pub fn initialize(&mut self) {
        self.world_from_body = UnitQuaternion::identity();
        self.euler = EulerAngles::default();
        self.euler_singular = false;
        self.translation = Translation::default();
        self.levelling.reset();
        self.previous = None;
        self.initialized = true;
    }

    /// One record, its state written into `shown` (in place: the navigator's state is updated,
    /// not rebuilt and copied, at every record). The solution is shown moved forward by
    /// `latency_s`, the time its record's motion happened before the record's time
    /// (`nav::latency`; 0 for a source in SI).
    pub fn process(
        &mut self,
        imu: &SiSample,
        latency_s: f64,
        events: &mut Vec<NavEvent>,
        shown: &mut LevellingState,
    ) {
        let dt_s = self
            .previous
            .map_or(0.0, |(_, _, t)| (imu.t_s - t).max(0.0));
        let diagnostics = if self.feedback_on {
            self.levelling
                .update(&self.world_from_body, &imu.accel_body_m_s2, dt_s)
        } else {
            LevellingDiagnostics {
                rate_offset_body_rad_s: self.levelling.rate_offset_body_rad_s(),
                ..Default::default()
            }
        };
        let rate_rad_s = imu.gyro_body_rad_s - diagnostics.rate_offset_body_rad_s
            + diagnostics.correction_body_rad_s;
        let rate0_rad_s = self.previous.map_or(rate_rad_s, |(w, _, _)| w);

        match self.mechanisation {
            Mechanisation::Quaternion => {
                self.world_from_body = strapdown::quaternion_step(
                    &self.world_from_body,
                    &rate0_rad_s,
                    &rate_rad_s,
                    dt_s,
                );
                // The Euler angles are only shown in this mechanisation: computed below, once,
                // of the attitude shown.
            }
            Mechanisation::Euler => {
                // As the seed did: one rate per record, summed.
                match strapdown::euler_step(&self.euler, &rate_rad_s, dt_s) {
                    Some(next) => {
                        self.euler = next;
                        self.euler_singular = false;
                    }
                    None if !self.euler_singular => {
                        self.euler_singular = true;
                        events.push(NavEvent::EulerSingular {
                            pitch_deg: self.euler.pitch_rad.to_degrees(),
                        });
                    }
                    None => {}
                }
                self.world_from_body = self.euler.to_quaternion();
            }
        }

        let accel_world_m_s2 =
            strapdown::accel_world_m_s2(&self.world_from_body, &imu.accel_body_m_s2);
        if self.initialized {
            let accel0 = self.previous.map_or(accel_world_m_s2, |(_, a, _)| a);
            self.translation.step(&accel0, &accel_world_m_s2, dt_s);
        }
        self.previous = Some((rate_rad_s, accel_world_m_s2, imu.t_s));

        *shown = LevellingState {
            solution: Solution {
                world_from_body: self.world_from_body,
                angles: self.euler,
                velocity_world_m_s: self.translation.velocity_world_m_s,
                position_world_m: self.translation.position_world_m,
                gyro_bias_body_rad_s: diagnostics.rate_offset_body_rad_s,
                accel_bias_body_m_s2: Vector3::zeros(),
                gyro_scale_error_body: nalgebra::Matrix3::zeros(),
                sigma: None,
            },
            diagnostics,
            feedback_on: self.feedback_on,
        };
        let solution = &mut shown.solution;
        super::latency::move_forward(solution, &rate_rad_s, &accel_world_m_s2, latency_s);
        if self.mechanisation == Mechanisation::Quaternion || latency_s > 0.0 {
            solution.angles = EulerAngles::from_quaternion(&solution.world_from_body);
        }
    }
}
