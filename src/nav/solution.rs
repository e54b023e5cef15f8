//! The navigation solution every mode fills: attitude, velocity, position and the sensor
//! biases it has estimated, with their 1 σ where the mode keeps a covariance (the filter; the
//! levelling has none).

use crate::attitude::EulerAngles;
use nalgebra::{Matrix3, UnitQuaternion, Vector3};

/// 1 σ of a solution's parts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sigma {
    /// Attitude error in the world frame: tilt about east, tilt about north, heading, rad.
    pub attitude_world_rad: Vector3<f64>,
    pub velocity_world_m_s: Vector3<f64>,
    pub position_world_m: Vector3<f64>,
    /// Covariance of the east and north position errors, m² (their correlation: a car's
    /// error ellipse turns with the road).
    pub position_east_north_m2: f64,
    pub gyro_bias_body_rad_s: Vector3<f64>,
    pub accel_bias_body_m_s2: Vector3<f64>,
    /// Of each element of the gyros' scale and cross-axis error E (fraction).
    pub gyro_scale_error_body: Matrix3<f64>,
}

impl Sigma {
    /// The horizontal 1σ position ellipse: its half axes (major, minor), m, and the major
    /// axis's angle from east towards north, rad (the eigen decomposition of the east–north
    /// covariance block).
    pub fn horizontal_ellipse(&self) -> (f64, f64, f64) {
        let (a, b) = (
            self.position_world_m.x.powi(2),
            self.position_world_m.y.powi(2),
        );
        let c = self.position_east_north_m2;
        let mean = 0.5 * (a + b);
        let spread = (0.25 * (a - b).powi(2) + c * c).sqrt();
        let angle_rad = 0.5 * (2.0 * c).atan2(a - b);
        (
            (mean + spread).max(0.0).sqrt(),
            (mean - spread).max(0.0).sqrt(),
            angle_rad,
        )
    }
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
    /// The gyros' scale and cross-axis error the mode corrects, E (body frame, fraction): the
    /// rate is (I − E)·(reading − bias); its diagonal is each gyro's sensitivity error. The
    /// filter's estimate (`nav::filter::eskf`); zero for the levelling and for a log without
    /// a board file.
    pub gyro_scale_error_body: Matrix3<f64>,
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
            gyro_scale_error_body: Matrix3::zeros(),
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

#[cfg(test)]
mod tests {
    use super::*;

    fn sigma(east_m: f64, north_m: f64, cov_m2: f64) -> Sigma {
        Sigma {
            attitude_world_rad: Vector3::zeros(),
            velocity_world_m_s: Vector3::zeros(),
            position_world_m: Vector3::new(east_m, north_m, 1.0),
            position_east_north_m2: cov_m2,
            gyro_bias_body_rad_s: Vector3::zeros(),
            accel_bias_body_m_s2: Vector3::zeros(),
            gyro_scale_error_body: Matrix3::zeros(),
        }
    }

    #[test]
    fn the_ellipse_is_the_eigen_decomposition_of_the_east_north_block() {
        // Uncorrelated: the σs themselves, the major axis along the larger.
        let (major, minor, angle) = sigma(2.0, 1.0, 0.0).horizontal_ellipse();
        assert!((major - 2.0).abs() < 1e-12 && (minor - 1.0).abs() < 1e-12 && angle.abs() < 1e-12);
        let (_, _, angle) = sigma(1.0, 2.0, 0.0).horizontal_ellipse();
        assert!((angle - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        // [[2, 1], [1, 2]]: eigenvalues 3 and 1, the major axis north-east.
        let s2 = 2f64.sqrt();
        let (major, minor, angle) = sigma(s2, s2, 1.0).horizontal_ellipse();
        assert!((major - 3f64.sqrt()).abs() < 1e-12 && (minor - 1.0).abs() < 1e-12);
        assert!((angle - std::f64::consts::FRAC_PI_4).abs() < 1e-12);
    }
}
