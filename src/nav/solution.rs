//! The navigation solution every mode fills: attitude, velocity, position and the sensor
//! biases it has estimated, with their 1 σ where the mode keeps a covariance (the filter; the
//! levelling has none).

use crate::attitude::EulerAngles;
use nalgebra::{UnitQuaternion, Vector3};

/// 1 σ of a solution's parts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sigma {
    /// Attitude error in the world frame: tilt about east, tilt about north, heading, rad.
    pub attitude_world_rad: Vector3<f64>,
    pub velocity_world_m_s: Vector3<f64>,
    pub position_world_m: Vector3<f64>,
    pub gyro_bias_body_rad_s: Vector3<f64>,
    pub accel_bias_body_m_s2: Vector3<f64>,
}

/// One mode's solution after a record.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Solution {
    pub world_from_body: UnitQuaternion<f64>,
    pub angles: EulerAngles,
    pub velocity_world_m_s: Vector3<f64>,
    pub position_world_m: Vector3<f64>,
    /// Gyro bias the mode subtracts (body frame), rad/s: the filter's estimate, the levelling's
    /// learned rate offset.
    pub gyro_bias_body_rad_s: Vector3<f64>,
    /// Accelerometer bias the mode subtracts (body frame), m/s² (zero for the levelling).
    pub accel_bias_body_m_s2: Vector3<f64>,
    pub sigma: Option<Sigma>,
}

impl Default for Solution {
    fn default() -> Self {
        Self {
            world_from_body: UnitQuaternion::identity(),
            angles: EulerAngles::default(),
            velocity_world_m_s: Vector3::zeros(),
            position_world_m: Vector3::zeros(),
            gyro_bias_body_rad_s: Vector3::zeros(),
            accel_bias_body_m_s2: Vector3::zeros(),
            sigma: None,
        }
    }
}

impl Solution {
    /// Angle between the estimated and the true vertical, rad.
    pub fn tilt_error_rad(&self, true_world_from_body: &UnitQuaternion<f64>) -> f64 {
        let up_est = self.world_from_body.inverse() * Vector3::z();
        let up_true = true_world_from_body.inverse() * Vector3::z();
        up_est.angle(&up_true)
    }

    /// Heading error (estimated − true), wrapped to ±π, rad.
    pub fn heading_error_rad(&self, true_world_from_body: &UnitQuaternion<f64>) -> f64 {
        crate::attitude::wrap_pi(
            self.angles.heading_rad
                - EulerAngles::from_quaternion(true_world_from_body).heading_rad,
        )
    }
}
