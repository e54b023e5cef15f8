//! Entity paths of the recording, in one place: the blueprint, the logger and the tests agree
//! on them by using these names.

pub const TIMELINE: &str = "sensor_time";

pub const HORIZON: &str = "cockpit/horizon";
pub const HORIZON_STATIC: &str = "cockpit/horizon/frame";
pub const HORIZON_STATIC_LABELS: &str = "cockpit/horizon/frame/labels";
pub const HORIZON_SKY: &str = "cockpit/horizon/sky";
pub const HORIZON_GROUND: &str = "cockpit/horizon/ground";
pub const HORIZON_SYMBOLS: &str = "cockpit/horizon/symbols";
pub const HORIZON_LABELS: &str = "cockpit/horizon/labels";
pub const COMPASS: &str = "cockpit/compass";
pub const COMPASS_STATIC: &str = "cockpit/compass/frame";
pub const COMPASS_STATIC_LABELS: &str = "cockpit/compass/frame/labels";
pub const COMPASS_CARD: &str = "cockpit/compass/card";
pub const COMPASS_CARD_LABELS: &str = "cockpit/compass/card/labels";
pub const COMPASS_READOUT: &str = "cockpit/compass/readout";

pub const ATTITUDE: &str = "attitude";
pub const ATTITUDE_ROSE: &str = "attitude/reference/rose";
pub const ATTITUDE_ROSE_LABELS: &str = "attitude/reference/labels";
pub const ATTITUDE_UP: &str = "attitude/reference/up";
pub const ATTITUDE_UP_LABEL: &str = "attitude/reference/up_label";
pub const ATTITUDE_BOARD: &str = "attitude/board";
pub const ATTITUDE_BOARD_BOX: &str = "attitude/board/box";
pub const ATTITUDE_BOARD_NOSE: &str = "attitude/board/nose";
pub const ATTITUDE_TRUE_BOARD: &str = "attitude/true_board";
pub const ATTITUDE_TRUE_BOARD_BOX: &str = "attitude/true_board/box";
pub const ATTITUDE_TRUE_BOARD_NOSE: &str = "attitude/true_board/nose";

pub const WORLD: &str = "world";
/// Translation only: the Cockpit mode's estimated position. Everything drawn about the board
/// hangs below it, so the view with this origin follows the board while the whole-path view
/// (origin `world`) shows the same entities where they are.
pub const FOLLOW: &str = "world/follow";
/// Rings of 1 m and 10 m about the estimated board (static, below `FOLLOW`).
pub const FOLLOW_SCALE: &str = "world/follow/scale";
/// Rotation only (below `FOLLOW`): the estimated attitude.
pub const BOARD: &str = "world/follow/board";
pub const BOARD_BOX: &str = "world/follow/board/box";
/// A point of fixed screen size at the board, so it never shrinks to nothing.
pub const BOARD_MARKER: &str = "world/follow/board/marker";
/// The true board relative to the estimated one: translation true − estimated position.
pub const TRUE_BOARD: &str = "world/follow/true_board";
pub const TRUE_BOARD_BOX: &str = "world/follow/true_board/box";
pub const TRUE_BOARD_MARKER: &str = "world/follow/true_board/marker";
/// The filter's horizontal 1σ position ellipse about the estimate (east, north).
pub const POSITION_SIGMA: &str = "world/follow/position_sigma";
pub const PATH_TRUE: &str = "world/path/true";
pub const PATH_GPS: &str = "world/path/gps";
pub const GPS_FIX: &str = "world/gps";
pub const GPS_NMEA: &str = "gps/nmea";
/// The map view (latitude, longitude): the current fix, the fixes' trail, the filter's path.
pub const MAP: &str = "map";
pub const MAP_GPS: &str = "map/gps";
pub const MAP_PATH_GPS: &str = "map/path/gps";
pub const MAP_PATH_FILTER: &str = "map/path/filter";

pub const RAW_TICKS: &str = "raw/ticks";
pub const RAW_ACCEL: &str = "raw/accel_m_s2";
pub const RAW_GYRO: &str = "raw/gyro_rad_s";
pub const RAW_TEMP: &str = "raw/temp_c";
pub const RAW_MAG: &str = "raw/mag_ut";

/// Per-mode series live under `nav/<mode>/…` and the truth under `nav/truth/…`, with the
/// same leaf names: `mode_path(ModeId::Filter, BANK)` is `nav/filter/attitude/bank_deg`.
pub const BANK: &str = "attitude/bank_deg";
pub const PITCH: &str = "attitude/pitch_deg";
pub const HEADING: &str = "attitude/heading_deg";
pub const VELOCITY: &str = "velocity_m_s";
pub const POSITION: &str = "position_m";
pub const POSITION_ERROR: &str = "position_error_m";
pub const GYRO_BIAS: &str = "gyro_bias_deg_s";
pub const ACCEL_BIAS: &str = "accel_bias_m_s2";
/// The gyros' sensitivity errors (the filter's scale states' diagonal; the simulator's
/// truth), %.
pub const GYRO_SCALE: &str = "gyro_scale_pct";
pub const TRUTH: &str = "nav/truth";
pub const NAV_LEVELLING_CORRECTION: &str = "nav/levelling/correction_deg_s";
pub const NAV_LEVELLING_TILT: &str = "nav/levelling/tilt_error_deg";
/// The filter's 1 σ of the attitude error (tilt east, tilt north, heading), deg.
pub const NAV_FILTER_ATTITUDE_SIGMA: &str = "nav/filter/attitude_sigma_deg";
/// The filter's 1 σ of position (east, north, up), m.
pub const NAV_FILTER_POSITION_SIGMA: &str = "nav/filter/position_sigma_m";
/// The filter's states and aid decisions on the timeline, one lane each (see `mode_series`).
pub const NAV_FILTER_LANES: &str = "nav/filter/lanes";
/// Each aid source's normalised innovation squared, the χ² gate's statistic.
pub const NAV_FILTER_TEST_RATIO: &str = "nav/filter/aid/test_ratio";
/// Aid sources' innovations: `nav/filter/aid/<kind>/innovation`.
pub const NAV_FILTER_AID: &str = "nav/filter/aid";

/// `nav/<mode>/<leaf>`.
pub fn mode_path(mode: crate::nav::ModeId, leaf: &str) -> String {
    format!("nav/{}/{leaf}", mode.name())
}

/// `nav/truth/<leaf>`.
pub fn truth_path(leaf: &str) -> String {
    format!("{TRUTH}/{leaf}")
}

/// `world/<mode>/path`: a mode's estimated path in the 3D view.
pub fn mode_world_path(mode: crate::nav::ModeId) -> String {
    format!("world/{}/path", mode.name())
}

pub const DROPPED: &str = "diagnostics/dropped_records";

pub const EVENTS: &str = "events";
