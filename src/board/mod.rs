//! The sensor board of the seed (§4–5) as the DAQ card saw it: seven analog channels, each a
//! sensor, a 2nd-order Butterworth low-pass, an amplifier around the 2.5 V working point, and a
//! 12-bit 0–5 V converter.
//!
//! This module is shared by the simulator (SI → volts → ticks) and the navigation's sensor
//! model (ticks → SI), so both sides use one description of the analog chain. Gains and
//! cut-offs are Table 2 of the seed. Sensor sensitivities are datasheet figures; each one's
//! source is written beside it.

pub mod adc;
pub mod calibration;
pub mod channel;
pub mod description;
pub mod filter;

pub use adc::{ADC_MAX_TICKS, Adc};
pub use channel::{
    ACCEL_CHANNELS, BoardSpec, CHANNEL_COUNT, CHANNELS, Channel, ChannelSpec, GYRO_CHANNELS,
    MOTION_CHANNELS,
};
pub use description::{BoardDescription, PartErrors, PartKind};
