//! The magnetometer as a compass, and how the filter tells the Earth's field from a disturbed
//! one: the field learned at Initialize (its norm and dip in the world frame) is the
//! reference; a later field whose norm or dip leaves the reference by more than a tolerance is
//! a disturbance — a magnet, a steel table, a motor — and is not used. The same two tests are
//! VQF's magnetic disturbance rejection (D. Laidig and T. Seel, "VQF: Highly accurate IMU
//! orientation estimation with bias estimation and magnetic disturbance rejection",
//! Information Fusion 91, 2023, §3.3), without its re-learning of a new reference, which
//! could adopt a magnet fixed to the board as north.
//!
//! Only the horizontal direction of the field enters the filter, as a heading: the dip and
//! the norm say nothing about north, and letting the vertical component act on the tilt would
//! hand every disturbance a lever on the horizon.

use nalgebra::Vector3;

/// Tolerances of the disturbance test and the heading's noise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MagSettings {
    /// Largest relative change of the field norm, fraction. 10 %: the Earth's field varies by
    /// far less over a room or a town; steel structures indoors change it by 5–10 % close by.
    pub norm_tolerance: f64,
    /// Largest change of the dip angle, rad. 10° (as VQF's default): a disturbance that keeps
    /// the norm nearly always turns the field out of its plane.
    pub dip_tolerance_rad: f64,
    /// 1 σ of a heading measurement from an accepted field, rad: what remains of soft and hard
    /// iron and indoor distortion after the tests above, 20° (chosen: a distortion that turns
    /// the horizontal field by 20° changes the norm by as little as 2 % when it lies in the
    /// horizontal plane, so the tests above let it through; indoors, near steel, such turns are
    /// common. One such measurement per second of motion (`distortion_time_s`) still bounds
    /// the gyros' heading drift — 20°/√60 ≈ 2.6° after a minute with nothing else — while
    /// one local distortion moves the heading little).
    pub heading_sigma_rad: f64,
    /// How long one distortion lasts while the board moves, s: 0.5 s. A distortion is a
    /// property of the place and of the board's orientation (the steel nearby, the sensor's
    /// own soft and hard iron residue turning with it), not of the instant: a hand moves a
    /// board by centimetres and turns it by tens of degrees within half a second, and only
    /// then does the field it sees err differently. Every epoch's heading within that time
    /// is the same measurement again, so the filter spreads one measurement's information
    /// over 2 × 0.5 s of epochs (its σ² times that many), as it does the plumb line's over
    /// its low-pass; the χ² gate still judges each epoch by the one measurement's σ.
    /// At rest the place and the orientation do not change at all, and the compass could
    /// wait; it does not, because the rest detector can be wrong about a rest and a compass
    /// that waits through a long one leaves the heading's σ at Initialize's 20°, its gate
    /// wide open when a disturbance comes (tried on BROAD, session 17, before the log's
    /// accelerometer offset was made a constant: heading 1.08° → 0.96° with the
    /// rest detector of today, which finds that IMU lying on a table at rest only now and
    /// then, but 5.3° — trial 33's attached magnet taken for north, 23° — with one that finds
    /// the whole of its first 40 s at rest; README, "BROAD").
    pub distortion_time_s: f64,
    /// The Earth's field is 22–67 µT everywhere (IGRF); a reference outside 15–100 µT is no
    /// Earth field and the magnetometer is not used at all.
    pub plausible_norm_ut: (f64, f64),
    /// The horizontal part must be at least this fraction of the norm (near the magnetic
    /// poles a compass has no direction).
    pub min_horizontal_fraction: f64,
}

impl Default for MagSettings {
    fn default() -> Self {
        Self {
            norm_tolerance: 0.10,
            dip_tolerance_rad: 10f64.to_radians(),
            heading_sigma_rad: 20f64.to_radians(),
            distortion_time_s: 0.5,
            plausible_norm_ut: (15.0, 100.0),
            min_horizontal_fraction: 0.15,
        }
    }
}

/// The Earth's field as seen at Initialize, in the world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MagReference {
    pub norm_ut: f64,
    /// Dip: angle below the horizontal, rad (positive in the northern hemisphere).
    pub dip_rad: f64,
    /// Direction of the horizontal part, clockwise from the world's y axis, rad.
    pub azimuth_rad: f64,
}

/// Dip (below horizontal) of a world-frame field.
pub fn dip_rad(field_world_ut: &Vector3<f64>) -> f64 {
    (-field_world_ut.z).atan2(field_world_ut.xy().norm())
}

/// Azimuth of a world-frame field's horizontal part, clockwise from y (north), rad.
pub fn azimuth_rad(field_world_ut: &Vector3<f64>) -> f64 {
    field_world_ut.x.atan2(field_world_ut.y)
}

/// Why a field is not used.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MagCheck {
    /// Use it: the attitude error about up it measures, δθ_z of `eskf` (the truth's heading
    /// from the estimate's, anticlockwise), rad.
    Heading {
        error_rad: f64,
    },
    Disturbed,
}

impl MagReference {
    /// The reference from a world-frame field, or `None` if it is no plausible Earth field.
    pub fn learn(field_world_ut: &Vector3<f64>, settings: &MagSettings) -> Option<Self> {
        let norm_ut = field_world_ut.norm();
        let (lo, hi) = settings.plausible_norm_ut;
        let horizontal = field_world_ut.xy().norm();
        (norm_ut.is_finite()
            && (lo..=hi).contains(&norm_ut)
            && horizontal >= settings.min_horizontal_fraction * norm_ut)
            .then(|| Self {
                norm_ut,
                dip_rad: dip_rad(field_world_ut),
                azimuth_rad: azimuth_rad(field_world_ut),
            })
    }

    /// Test a field measured in the (estimated) world frame.
    pub fn check(&self, field_world_ut: &Vector3<f64>, settings: &MagSettings) -> MagCheck {
        let norm = field_world_ut.norm();
        let disturbed = !norm.is_finite()
            || (norm / self.norm_ut - 1.0).abs() > settings.norm_tolerance
            || (dip_rad(field_world_ut) - self.dip_rad).abs() > settings.dip_tolerance_rad
            || field_world_ut.xy().norm() < settings.min_horizontal_fraction * norm;
        if disturbed {
            return MagCheck::Disturbed;
        }
        // The estimate turned by +δψ (anticlockwise, ENU) sees the field turned by −δψ, whose
        // clockwise azimuth is then larger by δψ.
        let error_rad = crate::attitude::wrap_pi(azimuth_rad(field_world_ut) - self.azimuth_rad);
        MagCheck::Heading { error_rad }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;

    fn earth() -> Vector3<f64> {
        // Zurich: ~21.5 µT north, ~43 µT down.
        Vector3::new(0.0, 21.5, -43.0)
    }

    #[test]
    fn a_heading_error_is_measured_with_its_sign() {
        let s = MagSettings::default();
        let r = MagReference::learn(&earth(), &s).unwrap();
        assert!((r.dip_rad.to_degrees() - 63.43).abs() < 0.01);
        // The truth is turned anticlockwise by δθ_z = 3° from the estimate: the field seen in
        // the estimated world frame is then turned by −3° about up.
        let est_from_true = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 3f64.to_radians());
        let seen = est_from_true.inverse() * earth();
        match r.check(&seen, &s) {
            MagCheck::Heading { error_rad } => {
                assert!(
                    (error_rad.to_degrees() - 3.0).abs() < 1e-9,
                    "{}",
                    error_rad.to_degrees()
                )
            }
            MagCheck::Disturbed => panic!("an undisturbed field was rejected"),
        }
    }

    #[test]
    fn a_magnet_is_a_disturbance_and_no_earth_field_is_no_reference() {
        let s = MagSettings::default();
        let r = MagReference::learn(&earth(), &s).unwrap();
        assert_eq!(r.check(&(earth() * 1.3), &s), MagCheck::Disturbed);
        let tilted_down = Vector3::new(0.0, 10.0, -46.9); // same norm, dip 78°
        assert_eq!(r.check(&tilted_down, &s), MagCheck::Disturbed);
        assert!(MagReference::learn(&Vector3::new(0.0, 300.0, -100.0), &s).is_none());
        assert!(MagReference::learn(&Vector3::new(f64::NAN, 1.0, 1.0), &s).is_none());
    }
}
