//! The names (ASCII form) and codes (binary form) that commands and note levels are written
//! with: one table each, its names and codes derived (`strum`), shared by both forms.
//!
//! These are on-disk words: a name or a code never changes and a new variant only adds one,
//! or recordings written before stop reading (the round-trip tests and
//! docs/recording-format.md pin them).

use crate::output::EventLevel;
use crate::sample::Command;
use strum::{EnumString, FromRepr, IntoStaticStr, VariantArray};

/// A [`Command`] as a recording stores it: fieldless, so that `Feedback(on)` gets a name and
/// a code per value. The discriminant is the binary code, the strum name the ASCII word.
#[derive(Clone, Copy, IntoStaticStr, EnumString, FromRepr, VariantArray)]
#[repr(u8)]
pub(super) enum RecordedCommand {
    NullStart = 0,
    NullStop = 1,
    Initialize = 2,
    #[strum(serialize = "Feedback on")]
    FeedbackOn = 3,
    #[strum(serialize = "Feedback off")]
    FeedbackOff = 4,
    FeedbackToggle = 5,
    NullToggle = 6,
}

impl From<Command> for RecordedCommand {
    fn from(c: Command) -> Self {
        match c {
            Command::NullStart => Self::NullStart,
            Command::NullStop => Self::NullStop,
            Command::Initialize => Self::Initialize,
            Command::Feedback(true) => Self::FeedbackOn,
            Command::Feedback(false) => Self::FeedbackOff,
            Command::FeedbackToggle => Self::FeedbackToggle,
            Command::NullToggle => Self::NullToggle,
        }
    }
}

impl From<RecordedCommand> for Command {
    fn from(c: RecordedCommand) -> Self {
        match c {
            RecordedCommand::NullStart => Self::NullStart,
            RecordedCommand::NullStop => Self::NullStop,
            RecordedCommand::Initialize => Self::Initialize,
            RecordedCommand::FeedbackOn => Self::Feedback(true),
            RecordedCommand::FeedbackOff => Self::Feedback(false),
            RecordedCommand::FeedbackToggle => Self::FeedbackToggle,
            RecordedCommand::NullToggle => Self::NullToggle,
        }
    }
}

/// Every command a recording can hold, in code order (for messages and tests).
pub(super) fn all_commands() -> impl Iterator<Item = Command> {
    RecordedCommand::VARIANTS.iter().map(|&c| Command::from(c))
}

pub(super) fn command_name(c: Command) -> &'static str {
    RecordedCommand::from(c).into()
}

pub(super) fn command_from_name(name: &str) -> Option<Command> {
    name.parse::<RecordedCommand>().ok().map(Command::from)
}

pub(super) fn command_code(c: Command) -> u8 {
    RecordedCommand::from(c) as u8
}

pub(super) fn command_from_code(code: u8) -> Option<Command> {
    RecordedCommand::from_repr(code).map(Command::from)
}

/// The ASCII words of `names`, for a message: "a, b or c".
pub(super) fn one_of(names: &[&str]) -> String {
    match names {
        [] => String::new(),
        [one] => (*one).to_string(),
        [rest @ .., last] => format!("{} or {last}", rest.join(", ")),
    }
}

/// The ASCII words of every command, for a message.
pub(super) fn command_names() -> Vec<&'static str> {
    all_commands().map(command_name).collect()
}

pub(super) fn level_name(l: EventLevel) -> &'static str {
    l.into()
}

pub(super) fn level_from_name(name: &str) -> Option<EventLevel> {
    name.parse().ok()
}

pub(super) fn level_code(l: EventLevel) -> u8 {
    l as u8
}

pub(super) fn level_from_code(code: u8) -> Option<EventLevel> {
    EventLevel::from_repr(code)
}

/// The ASCII words of every note level, for a message.
pub(super) fn level_names() -> Vec<&'static str> {
    EventLevel::VARIANTS
        .iter()
        .map(|&l| level_name(l))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The words and codes on disk, written out once: a derive that changed them would break
    /// every recording made before.
    #[test]
    fn the_on_disk_names_and_codes_do_not_change() {
        let commands: Vec<(&str, u8)> = all_commands()
            .map(|c| (command_name(c), command_code(c)))
            .collect();
        assert_eq!(
            commands,
            [
                ("NullStart", 0),
                ("NullStop", 1),
                ("Initialize", 2),
                ("Feedback on", 3),
                ("Feedback off", 4),
                ("FeedbackToggle", 5),
                ("NullToggle", 6),
            ]
        );
        let levels: Vec<(&str, u8)> = EventLevel::VARIANTS
            .iter()
            .map(|&l| (level_name(l), level_code(l)))
            .collect();
        assert_eq!(levels, [("info", 0), ("warn", 1), ("error", 2)]);
        for c in all_commands() {
            assert_eq!(command_from_name(command_name(c)), Some(c));
            assert_eq!(command_from_code(command_code(c)), Some(c));
        }
        for &l in EventLevel::VARIANTS {
            assert_eq!(level_from_name(level_name(l)), Some(l));
            assert_eq!(level_from_code(level_code(l)), Some(l));
        }
        assert_eq!(command_from_code(7), None);
        assert_eq!(level_from_code(3), None);
        // Matched whole and by case, as before.
        assert_eq!(command_from_name("feedback on"), None);
        assert_eq!(level_from_name("Info"), None);
    }

    #[test]
    fn a_list_of_names_reads_as_a_sentence() {
        assert_eq!(one_of(&level_names()), "info, warn or error");
        assert_eq!(one_of(&["a"]), "a");
    }
}
