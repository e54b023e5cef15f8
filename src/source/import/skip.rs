//! Why a line was not used, as a small closed set: counted per kind for the summary, and
//! each kind's notes limited separately so that one broken column does not hide another fault.

use std::fmt;

/// The reason a line of a log was skipped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum SkipKind {
    /// Fewer fields than the mapping's highest column.
    TooFewFields,
    /// A mapped field is empty (`1,,3`).
    EmptyField,
    /// A mapped field is text, not a number.
    NotANumber,
    /// A mapped field is NaN or infinite.
    NotFinite,
    /// The mapping does not fit the log (a column name not in the header): every line.
    Mapping,
    /// The time is earlier than the previous sample's.
    TimeBackwards,
    /// The time equals the previous sample's.
    TimeRepeated,
    /// The time jumps ahead and the next sample does not follow it.
    TimeOutOfLine,
    /// A reading beyond any IMU's range (a corrupted number that still parses).
    BeyondRange,
    /// Increments (angle, velocity) with no interval to divide by: the first sample of a log
    /// without `rate=`.
    NoInterval,
}

impl SkipKind {
    pub const ALL: [SkipKind; 10] = [
        SkipKind::TooFewFields,
        SkipKind::EmptyField,
        SkipKind::NotANumber,
        SkipKind::NotFinite,
        SkipKind::Mapping,
        SkipKind::TimeBackwards,
        SkipKind::TimeRepeated,
        SkipKind::TimeOutOfLine,
        SkipKind::BeyondRange,
        SkipKind::NoInterval,
    ];

    /// How the summary names it ("3 not a number").
    pub fn label(self) -> &'static str {
        match self {
            SkipKind::TooFewFields => "too few fields",
            SkipKind::EmptyField => "empty field",
            SkipKind::NotANumber => "not a number",
            SkipKind::NotFinite => "NaN or infinite",
            SkipKind::Mapping => "mapping does not fit",
            SkipKind::TimeBackwards => "time backwards",
            SkipKind::TimeRepeated => "time repeated",
            SkipKind::TimeOutOfLine => "time out of line",
            SkipKind::BeyondRange => "beyond any IMU's range",
            SkipKind::NoInterval => "increment without an interval",
        }
    }

    pub fn index(self) -> usize {
        self as usize
    }
}

impl fmt::Display for SkipKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.label())
    }
}

/// Skipped lines per kind.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SkipCounts([u64; SkipKind::ALL.len()]);

impl SkipCounts {
    pub fn add(&mut self, kind: SkipKind) {
        self.0[kind.index()] += 1;
    }

    pub fn get(&self, kind: SkipKind) -> u64 {
        self.0[kind.index()]
    }

    pub fn total(&self) -> u64 {
        self.0.iter().sum()
    }
}

/// "2 too few fields, 1 not a number" (the kinds that occurred), or "none".
impl fmt::Display for SkipCounts {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let parts: Vec<String> = SkipKind::ALL
            .iter()
            .filter(|k| self.get(**k) > 0)
            .map(|k| format!("{} {}", self.get(*k), k.label()))
            .collect();
        if parts.is_empty() {
            f.write_str("none")
        } else {
            f.write_str(&parts.join(", "))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_and_text() {
        let mut c = SkipCounts::default();
        assert_eq!(c.to_string(), "none");
        c.add(SkipKind::NotANumber);
        c.add(SkipKind::TooFewFields);
        c.add(SkipKind::TooFewFields);
        assert_eq!(c.total(), 3);
        assert_eq!(c.to_string(), "2 too few fields, 1 not a number");
        for (i, k) in SkipKind::ALL.iter().enumerate() {
            assert_eq!(k.index(), i);
        }
    }
}
