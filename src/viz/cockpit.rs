//! Geometry of the Cockpit (seed §5.3.1): an artificial horizon and a compass, as plain 2D line
//! strips and labels. Pure functions of the attitude, so the drawing is unit-tested without a
//! viewer; `viz::log` turns them into Rerun primitives.
//!
//! Coordinates: instrument units, origin at the instrument centre, x right, **y up** (the usual
//! mathematical frame; the logger flips y for Rerun's y-down 2D views). The horizon has radius
//! [`HORIZON_RADIUS`]. Rerun has no filled polygons, so sky and ground are painted with thick
//! parallel strips (radius = half their spacing, overlapping slightly) clipped to the dial.
//!
//! Conventions a pilot expects: in a right bank the horizon turns anticlockwise on the dial
//! (the world rolls opposite to the aircraft); nose up moves the horizon down; the bank scale
//! is fixed at the top and the sky pointer turns with the horizon; the compass rose turns so
//! that the heading flown is under the fixed lubber line at the top.

/// A point in instrument units (x right, y up).
pub type P2 = [f64; 2];

/// Radius of the horizon dial, instrument units.
pub const HORIZON_RADIUS: f64 = 100.0;
/// Vertical shift of the horizon per degree of pitch.
pub const UNITS_PER_PITCH_DEG: f64 = 2.0;
/// Radius of the compass rose.
pub const COMPASS_RADIUS: f64 = 100.0;

pub const SKY_RGBA: u32 = 0x2f78c8ff;
pub const GROUND_RGBA: u32 = 0x8a5a2eff;
pub const WHITE_RGBA: u32 = 0xffffffff;
pub const AIRCRAFT_RGBA: u32 = 0xffc20eff;
pub const BEZEL_RGBA: u32 = 0x505050ff;
pub const CASE_RGBA: u32 = 0x2a2a2aff;

/// Drawing order of the layers (higher on top): moving fill, moving symbols, fixed frame.
pub const DRAW_ORDER_FILL: f32 = 10.0;
pub const DRAW_ORDER_SYMBOLS: f32 = 20.0;
pub const DRAW_ORDER_FRAME: f32 = 30.0;

/// Spacing of the fill strips; each strip's radius is a little over half of it.
const FILL_SPACING: f64 = 5.0;

/// One polyline with its colour and half-width (instrument units).
#[derive(Debug, Clone, PartialEq)]
pub struct Strip {
    pub points: Vec<P2>,
    pub rgba: u32,
    pub radius: f64,
}

/// One text label anchored at a point.
#[derive(Debug, Clone, PartialEq)]
pub struct Label {
    pub at: P2,
    pub text: String,
    pub rgba: u32,
}

/// A drawn layer: strips and labels.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Layer {
    pub strips: Vec<Strip>,
    pub labels: Vec<Label>,
}

fn rotate(p: P2, angle_rad: f64) -> P2 {
    let (s, c) = angle_rad.sin_cos();
    [c * p[0] - s * p[1], s * p[0] + c * p[1]]
}

fn polar(radius: f64, angle_rad: f64) -> P2 {
    [radius * angle_rad.cos(), radius * angle_rad.sin()]
}

/// Clip segment a–b to the disc of radius `r` about the origin; `None` if it misses.
pub fn clip_segment_to_circle(a: P2, b: P2, r: f64) -> Option<(P2, P2)> {
    let d = [b[0] - a[0], b[1] - a[1]];
    let qa = d[0] * d[0] + d[1] * d[1];
    let qb = 2.0 * (a[0] * d[0] + a[1] * d[1]);
    let qc = a[0] * a[0] + a[1] * a[1] - r * r;
    if qa == 0.0 {
        return (qc <= 0.0).then_some((a, b));
    }
    let disc = qb * qb - 4.0 * qa * qc;
    if disc <= 0.0 {
        return None;
    }
    let sq = disc.sqrt();
    let t0 = ((-qb - sq) / (2.0 * qa)).max(0.0);
    let t1 = ((-qb + sq) / (2.0 * qa)).min(1.0);
    (t0 < t1).then(|| {
        let at = |t: f64| [a[0] + t * d[0], a[1] + t * d[1]];
        (at(t0), at(t1))
    })
}

/// Maps a point of the horizon frame (x along the horizon, y up from it, in units at zero
/// pitch) to the dial: shift down by the pitch, turn by the bank.
struct HorizonFrame {
    bank_rad: f64,
    pitch_shift: f64,
}

impl HorizonFrame {
    fn new(bank_deg: f64, pitch_deg: f64) -> Self {
        Self {
            bank_rad: bank_deg.to_radians(),
            pitch_shift: -pitch_deg * UNITS_PER_PITCH_DEG,
        }
    }
    fn to_dial(&self, p: P2) -> P2 {
        rotate([p[0], p[1] + self.pitch_shift], self.bank_rad)
    }
    /// A horizon-parallel line at height `h` (horizon frame), clipped to radius `r`.
    fn clipped_line(&self, h: f64, half_length: f64, r: f64) -> Option<(P2, P2)> {
        clip_segment_to_circle(
            self.to_dial([-half_length, h]),
            self.to_dial([half_length, h]),
            r,
        )
    }
}

/// Half-width of the fill strips: a little over half their spacing, so neighbours overlap.
pub const FILL_STRIP_RADIUS: f64 = 0.5 * FILL_SPACING * 1.1;

/// The moving part of the horizon: the sky's and the ground's fill strips (each set shares
/// one colour and width, so the logger sends only their points).
pub struct HorizonFill {
    pub sky: Layer,
    pub ground: Layer,
}

impl HorizonFill {
    /// Both sets of strips, sky first.
    pub fn strips(&self) -> impl Iterator<Item = &Strip> {
        self.sky.strips.iter().chain(&self.ground.strips)
    }
}

/// The sky and ground fill at an attitude.
pub fn horizon_fill(bank_deg: f64, pitch_deg: f64) -> HorizonFill {
    let frame = HorizonFrame::new(bank_deg, pitch_deg);
    let r = HORIZON_RADIUS;
    let strip_radius = FILL_STRIP_RADIUS;
    // Horizon-frame heights of the fill lines: the first sits half a spacing from the horizon
    // so the sky/ground edge lies exactly on it. The range covers the dial at any pitch.
    let reach = r + (pitch_deg * UNITS_PER_PITCH_DEG).abs() + FILL_SPACING;
    let n = (reach / FILL_SPACING).ceil() as i32;
    let mut fill = HorizonFill {
        sky: Layer::default(),
        ground: Layer::default(),
    };
    for k in 0..n {
        let h = (f64::from(k) + 0.5) * FILL_SPACING;
        for (height, rgba, layer) in [
            (h, SKY_RGBA, &mut fill.sky),
            (-h, GROUND_RGBA, &mut fill.ground),
        ] {
            // Clipped at the dial; the strips' thickness overhangs it by less than the bezel
            // ring is wide, and the ring is drawn on top (see `DRAW_ORDER_*`).
            if let Some((a, b)) = frame.clipped_line(height, 2.0 * r, r) {
                layer.strips.push(Strip {
                    points: vec![a, b],
                    rgba,
                    radius: strip_radius,
                });
            }
        }
    }
    fill
}

/// The moving symbology: horizon line, pitch ladder with numbers, sky pointer, and the
/// numeric bank and pitch readout below the dial.
pub fn horizon_symbology(bank_deg: f64, pitch_deg: f64) -> Layer {
    let frame = HorizonFrame::new(bank_deg, pitch_deg);
    let r = HORIZON_RADIUS;
    let ladder_r = 0.78 * r;
    let mut layer = Layer::default();
    if let Some((a, b)) = frame.clipped_line(0.0, 2.0 * r, r) {
        layer.strips.push(Strip {
            points: vec![a, b],
            rgba: WHITE_RGBA,
            radius: 1.0,
        });
    }
    // Ladder: every 5° up to ±90°, long lines with numbers every 10°.
    for step in (-18..=18).filter(|&s| s != 0) {
        let deg = f64::from(step) * 5.0;
        let h = deg * UNITS_PER_PITCH_DEG;
        let major = step % 2 == 0;
        let half = if major { 22.0 } else { 11.0 };
        if let Some((a, b)) = frame.clipped_line(h, half, ladder_r) {
            layer.strips.push(Strip {
                points: vec![a, b],
                rgba: WHITE_RGBA,
                radius: 0.6,
            });
        }
        if major {
            for side in [-1.0, 1.0] {
                let at = frame.to_dial([side * (half + 9.0), h]);
                if at[0].hypot(at[1]) < ladder_r {
                    layer.labels.push(Label {
                        at,
                        text: format!("{}", deg.abs() as i32),
                        rgba: WHITE_RGBA,
                    });
                }
            }
        }
    }
    // Sky pointer: a triangle just inside the bank scale, turning with the horizon.
    let tip = rotate([0.0, r - 2.0], frame.bank_rad);
    let left = rotate([-5.0, r - 11.0], frame.bank_rad);
    let right = rotate([5.0, r - 11.0], frame.bank_rad);
    layer.strips.push(Strip {
        points: vec![tip, left, right, tip],
        rgba: AIRCRAFT_RGBA,
        radius: 0.9,
    });
    layer.labels.push(Label {
        at: [0.0, -r - 17.0],
        text: format!(
            "BANK {}   PITCH {}",
            fmt_bank(bank_deg),
            fmt_pitch(pitch_deg)
        ),
        rgba: WHITE_RGBA,
    });
    layer
}

fn fmt_bank(bank_deg: f64) -> String {
    let side = if bank_deg > 0.05 {
        " R"
    } else if bank_deg < -0.05 {
        " L"
    } else {
        ""
    };
    format!("{:5.1}°{side}", bank_deg.abs())
}

fn fmt_pitch(pitch_deg: f64) -> String {
    format!("{pitch_deg:+5.1}°")
}

/// The fixed parts of the horizon: bezel ring, bank scale (0, 10, 20, 30, 45, 60° each side)
/// and the aircraft symbol.
pub fn horizon_static() -> Layer {
    let r = HORIZON_RADIUS;
    let mut layer = Layer::default();
    layer.strips.push(circle(r + 2.5, 96, BEZEL_RGBA, 3.0));
    for deg in [
        -60.0, -45.0, -30.0, -20.0, -10.0, 0.0, 10.0, 20.0, 30.0, 45.0, 60.0f64,
    ] {
        let long = deg.abs() == 30.0 || deg.abs() == 60.0 || deg == 0.0;
        let a = 90f64.to_radians() + deg.to_radians();
        layer.strips.push(Strip {
            points: vec![
                polar(r + 3.0, a),
                polar(r + if long { 14.0 } else { 9.0 }, a),
            ],
            rgba: WHITE_RGBA,
            radius: if long { 1.0 } else { 0.7 },
        });
    }
    // The aircraft: two wings with their inner ends bent down, and a centre dot.
    for side in [-1.0, 1.0] {
        layer.strips.push(Strip {
            points: vec![[side * 62.0, 0.0], [side * 22.0, 0.0], [side * 22.0, -8.0]],
            rgba: AIRCRAFT_RGBA,
            radius: 2.2,
        });
    }
    layer.strips.push(circle(2.0, 12, AIRCRAFT_RGBA, 2.0));
    layer.strips.push(instrument_case());
    layer
}

/// The instrument's square case, a little larger than the dial and its readout. Rerun sizes a
/// 2D view to the line strips in it (labels do not count), so the case also keeps the view's
/// zoom fixed on the whole instrument whatever the moving parts do.
fn instrument_case() -> Strip {
    let e = HORIZON_RADIUS + 34.0;
    Strip {
        points: vec![[-e, -e], [e, -e], [e, e], [-e, e], [-e, -e]],
        rgba: CASE_RGBA,
        radius: 1.0,
    }
}

fn circle(radius: f64, segments: usize, rgba: u32, line_radius: f64) -> Strip {
    Strip {
        points: (0..=segments)
            .map(|k| polar(radius, std::f64::consts::TAU * k as f64 / segments as f64))
            .collect(),
        rgba,
        radius: line_radius,
    }
}

/// Where a bearing of the card appears on the dial when flying `heading_deg`: the flown heading
/// is at the top, bearings to the right of it are to the right.
pub fn rose_angle_rad(bearing_deg: f64, heading_deg: f64) -> f64 {
    (90.0 - (bearing_deg - heading_deg)).to_radians()
}

/// How far the compass card is turned (anticlockwise, y-up) when flying `heading_deg`: the
/// card of [`compass_card`] (drawn for 000°) turned by this shows `heading_deg` at the top.
pub fn card_turn_rad(heading_deg: f64) -> f64 {
    heading_deg.to_radians()
}

/// Turn a point of the card as the compass does when flying `heading_deg`.
pub fn turn_card_point(p: P2, heading_deg: f64) -> P2 {
    rotate(p, card_turn_rad(heading_deg))
}

/// The compass card drawn for heading 000°: ticks every 5°, longer every 10°, numbers every
/// 30° (aviation style: 3 = 030°) and N/E/S/W. The card is rigid, so it is logged once and
/// turned by a transform each frame.
pub fn compass_card() -> Layer {
    let r = COMPASS_RADIUS;
    let mut layer = Layer::default();
    for k in 0..72 {
        let bearing = f64::from(k) * 5.0;
        let a = rose_angle_rad(bearing, 0.0);
        let len = if k % 6 == 0 {
            14.0
        } else if k % 2 == 0 {
            10.0
        } else {
            6.0
        };
        layer.strips.push(Strip {
            points: vec![polar(r, a), polar(r - len, a)],
            rgba: WHITE_RGBA,
            radius: if k % 2 == 0 { 0.9 } else { 0.6 },
        });
        if k % 6 == 0 {
            let b = k / 6 * 3;
            let (text, rgba) = match b {
                0 => ("N".to_string(), 0xff5050ff),
                9 => ("E".to_string(), WHITE_RGBA),
                18 => ("S".to_string(), WHITE_RGBA),
                27 => ("W".to_string(), WHITE_RGBA),
                _ => (b.to_string(), WHITE_RGBA),
            };
            layer.labels.push(Label {
                at: polar(r - 27.0, a),
                text,
                rgba,
            });
        }
    }
    layer
}

/// A heading σ from which the readout says the heading is not known, °: a quarter turn (an
/// unknown one is 104°, a uniform direction's σ); the card still turns with the gyros.
pub const HEADING_UNKNOWN_SIGMA_DEG: f64 = 90.0;
/// A heading σ from which the readout gives it, °: below it the number speaks for itself.
pub const HEADING_SIGMA_SHOWN_DEG: f64 = 5.0;

/// The numeric heading below the compass, with its σ where that is large (`sigma_deg`: the
/// mode's heading σ, None for a mode without one).
pub fn compass_readout(heading_deg: f64, sigma_deg: Option<f64>) -> Layer {
    let degrees = heading_deg.rem_euclid(360.0).round() % 360.0;
    let text = match sigma_deg {
        Some(s) if s >= HEADING_UNKNOWN_SIGMA_DEG => "HDG unknown".to_string(),
        Some(s) if s >= HEADING_SIGMA_SHOWN_DEG => format!("HDG {degrees:03.0}° ±{s:.0}°"),
        _ => format!("HDG {degrees:03.0}°"),
    };
    Layer {
        strips: Vec::new(),
        labels: vec![Label {
            at: [0.0, -COMPASS_RADIUS - 17.0],
            text,
            rgba: WHITE_RGBA,
        }],
    }
}

/// The fixed parts of the compass: bezel, lubber line at the top, a small aircraft in the centre.
pub fn compass_static() -> Layer {
    let r = COMPASS_RADIUS;
    let mut layer = Layer::default();
    layer.strips.push(circle(r + 2.5, 96, BEZEL_RGBA, 3.0));
    layer.strips.push(Strip {
        points: vec![[0.0, r + 14.0], [0.0, r - 16.0]],
        rgba: AIRCRAFT_RGBA,
        radius: 1.6,
    });
    layer.strips.push(Strip {
        points: vec![[0.0, 22.0], [0.0, -18.0]],
        rgba: AIRCRAFT_RGBA,
        radius: 2.0,
    });
    layer.strips.push(Strip {
        points: vec![[-20.0, 4.0], [20.0, 4.0]],
        rgba: AIRCRAFT_RGBA,
        radius: 2.0,
    });
    layer.strips.push(Strip {
        points: vec![[-8.0, -16.0], [8.0, -16.0]],
        rgba: AIRCRAFT_RGBA,
        radius: 1.6,
    });
    layer.strips.push(instrument_case());
    layer
}

#[cfg(test)]
mod tests {
    use super::*;

    fn norm(p: P2) -> f64 {
        p[0].hypot(p[1])
    }

    #[test]
    fn clipping_keeps_chords_inside_the_circle() {
        let (a, b) = clip_segment_to_circle([-200.0, 60.0], [200.0, 60.0], 100.0).unwrap();
        assert!((a[0] + 80.0).abs() < 1e-9 && (b[0] - 80.0).abs() < 1e-9);
        assert!(clip_segment_to_circle([-200.0, 120.0], [200.0, 120.0], 100.0).is_none());
        // A segment wholly inside is unchanged.
        assert_eq!(
            clip_segment_to_circle([1.0, 2.0], [3.0, 4.0], 100.0),
            Some(([1.0, 2.0], [3.0, 4.0]))
        );
    }

    #[test]
    fn level_flight_splits_the_dial_into_sky_above_and_ground_below() {
        let fill = horizon_fill(0.0, 0.0);
        assert!(fill.strips().next().is_some());
        for s in fill.strips() {
            let y = s.points[0][1];
            match s.rgba {
                SKY_RGBA => assert!(y > 0.0),
                GROUND_RGBA => assert!(y < 0.0),
                other => panic!("unexpected colour {other:x}"),
            }
            assert!(s.points.iter().all(|&p| norm(p) <= HORIZON_RADIUS + 1e-9));
        }
        let sky = fill.strips().filter(|s| s.rgba == SKY_RGBA).count();
        let ground = fill.strips().count() - sky;
        assert_eq!(sky, ground);
    }

    #[test]
    fn nose_up_moves_the_horizon_down_and_right_bank_turns_it_anticlockwise() {
        let horizon_line =
            |bank: f64, pitch: f64| horizon_symbology(bank, pitch).strips[0].points.clone();
        let up = horizon_line(0.0, 10.0);
        assert!((up[0][1] + 10.0 * UNITS_PER_PITCH_DEG).abs() < 1e-9);
        let banked = horizon_line(30.0, 0.0);
        // Anticlockwise by 30°: the right end of the line rises.
        let (l, r) = (banked[0], banked[1]);
        let slope_deg = (r[1] - l[1]).atan2(r[0] - l[0]).to_degrees();
        assert!((slope_deg - 30.0).abs() < 1e-9, "{slope_deg}");
    }

    #[test]
    fn steep_pitch_fills_the_dial_with_sky() {
        let fill = horizon_fill(0.0, 70.0);
        assert!(fill.strips().all(|s| s.rgba == SKY_RGBA));
        // ... and covers it: strips reach from the bottom to the top of the dial.
        let ys: Vec<f64> = fill.strips().map(|s| s.points[0][1]).collect();
        let (lo, hi) = ys
            .iter()
            .fold((f64::MAX, f64::MIN), |(lo, hi), &y| (lo.min(y), hi.max(y)));
        assert!(
            lo < -HORIZON_RADIUS + FILL_SPACING && hi > HORIZON_RADIUS - FILL_SPACING,
            "{lo} {hi}"
        );
    }

    #[test]
    fn compass_puts_the_heading_under_the_lubber_line() {
        // Flying 090°: E at the top, N on the left.
        let card = compass_card();
        let find =
            |t: &str| turn_card_point(card.labels.iter().find(|l| l.text == t).unwrap().at, 90.0);
        let e = find("E");
        assert!(e[0].abs() < 1e-9 && e[1] > 0.0, "{e:?}");
        let n = find("N");
        assert!(n[0] < 0.0 && n[1].abs() < 1e-9, "{n:?}");
        // Flying 030°: the "3" is at the top.
        let three = turn_card_point(card.labels.iter().find(|l| l.text == "3").unwrap().at, 30.0);
        assert!(three[0].abs() < 1e-9 && three[1] > 0.0);
        assert_eq!(compass_readout(90.0, None).labels[0].text, "HDG 090°");
        assert_eq!(compass_readout(359.7, Some(2.0)).labels[0].text, "HDG 000°");
        assert_eq!(compass_readout(-45.0, None).labels[0].text, "HDG 315°");
        assert_eq!(
            compass_readout(120.0, Some(12.4)).labels[0].text,
            "HDG 120° ±12°"
        );
        assert_eq!(
            compass_readout(0.0, Some(103.9)).labels[0].text,
            "HDG unknown"
        );
    }

    #[test]
    fn readouts_say_left_and_right() {
        let text = |b: f64, p: f64| horizon_symbology(b, p).labels.last().unwrap().text.clone();
        assert!(text(12.34, -3.0).contains("12.3° R"));
        assert!(text(-45.0, 0.0).contains("45.0° L"));
        assert!(text(0.0, -3.0).contains("-3.0°"));
    }
}
