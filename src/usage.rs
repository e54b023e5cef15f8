//! A usage error in one line: what is wrong and why, the possible values where there are some,
//! and clap's suggestion where it has one — built from the error's context (`ContextKind`),
//! not from its rendered text, whose usage block is noise on a terminal that wants one line.
//!
//! The words follow clap's own rendering ("invalid value 'x' for '--preset <NAME>'"), so the
//! line reads as `--help` users expect.

use clap::error::{ContextKind, ContextValue, ErrorKind};

/// The line for `e` (without the program's name).
pub fn one_line(e: &clap::Error) -> String {
    let mut line = what(e);
    if e.kind() == ErrorKind::ValueValidation
        && let Some(why) = std::error::Error::source(e)
    {
        line.push_str(&format!(": {why}"));
    }
    if let Some(ContextValue::Strings(values)) = e.get(ContextKind::ValidValue) {
        line.push_str(&format!(" [possible values: {}]", values.join(", ")));
    }
    let suggested = [
        ContextKind::SuggestedValue,
        ContextKind::SuggestedArg,
        ContextKind::SuggestedSubcommand,
    ]
    .into_iter()
    .find_map(|kind| strings(e, kind));
    if let Some(similar) = suggested {
        line.push_str(&format!(" (a similar one: '{}')", similar.join("', '")));
    }
    line
}

/// What is wrong, with the argument and the value named.
fn what(e: &clap::Error) -> String {
    let arg = strings(e, ContextKind::InvalidArg);
    let value = strings(e, ContextKind::InvalidValue).map(|v| v.join(" "));
    let sub = strings(e, ContextKind::InvalidSubcommand);
    match (e.kind(), arg, value) {
        (ErrorKind::InvalidValue, Some(arg), Some(value)) if value.is_empty() => {
            format!("a value is required for '{}' but none was supplied", arg[0])
        }
        (ErrorKind::InvalidValue | ErrorKind::ValueValidation, Some(arg), Some(value)) => {
            format!("invalid value '{value}' for '{}'", arg[0])
        }
        (ErrorKind::TooManyValues, Some(arg), Some(value)) => {
            format!("unexpected value '{value}' for '{}'", arg[0])
        }
        (ErrorKind::UnknownArgument, Some(arg), _) => {
            format!("unexpected argument '{}' found", arg[0])
        }
        (ErrorKind::MissingRequiredArgument, Some(args), _) => format!(
            "the following required arguments were not provided: {}",
            args.join(" ")
        ),
        (ErrorKind::ArgumentConflict, Some(arg), _) => match strings(e, ContextKind::PriorArg) {
            Some(prior) if prior == arg => {
                format!("the argument '{}' cannot be used multiple times", arg[0])
            }
            Some(prior) => format!(
                "the argument '{}' cannot be used with '{}'",
                arg[0],
                prior.join("', '")
            ),
            None => format!("the argument '{}' cannot be used here", arg[0]),
        },
        (ErrorKind::InvalidSubcommand, _, _) if let Some(sub) = sub => {
            format!("unrecognized subcommand '{}'", sub[0])
        }
        (kind, arg, _) => {
            let described = kind.as_str().unwrap_or("invalid arguments");
            match (arg, sub) {
                (Some(arg), _) => format!("{described} ('{}')", arg.join("', '")),
                (None, Some(sub)) => format!("{described} ('{}')", sub.join("', '")),
                (None, None) => described.to_string(),
            }
        }
    }
}

/// A context value as text: one string or several.
fn strings(e: &clap::Error, kind: ContextKind) -> Option<Vec<String>> {
    match e.get(kind)? {
        ContextValue::String(s) => Some(vec![s.clone()]),
        ContextValue::Strings(v) if !v.is_empty() => Some(v.clone()),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::Cli;
    use clap::Parser;

    fn line(args: &[&str]) -> String {
        let e = Cli::try_parse_from(std::iter::once("lowcost-ins").chain(args.iter().copied()))
            .unwrap_err();
        one_line(&e)
    }

    #[test]
    fn an_unknown_name_is_listed_with_the_names_it_could_be() {
        assert_eq!(
            line(&["import", "x.csv", "--preset", "nope"]),
            "invalid value 'nope' for '--preset <NAME>' [possible values: xio, euroc, gnss-ins-sim]"
        );
        let l = line(&["import", "x.csv", "--preset", "eurocc"]);
        assert!(l.ends_with("(a similar one: 'euroc')"), "{l}");
    }

    #[test]
    fn a_refused_value_says_why() {
        let l = line(&["drift", "--seeds", "0"]);
        assert!(l.starts_with("invalid value '0' for '--seeds <SEEDS>': 0 is not in 1..=1000"));
        let l = line(&["--duration", "1e300"]);
        assert!(l.contains("1e300 s: a duration must be"), "{l}");
    }

    #[test]
    fn missing_and_conflicting_arguments_are_named() {
        assert_eq!(
            line(&["replay"]),
            "the following required arguments were not provided: <FILE>"
        );
        assert_eq!(
            line(&["record", "r.lcr", "--preset", "xio"]),
            "the following required arguments were not provided: --serial <PORT>"
        );
        let l = line(&[
            "record",
            "r.lcr",
            "--serial",
            "/dev/x",
            "--scenario",
            "loop",
        ]);
        assert!(l.starts_with("the argument '--serial <PORT>' cannot be used with '--scenario"));
        let l = line(&["allan"]);
        assert!(
            l.contains("required arguments were not provided: <FILE|--scenario"),
            "{l}"
        );
        assert_eq!(
            line(&["calibrate", "nope"]),
            "unrecognized subcommand 'nope'"
        );
        let l = line(&["--fats"]);
        assert_eq!(
            l,
            "unexpected argument '--fats' found (a similar one: '--fast')"
        );
    }
}
