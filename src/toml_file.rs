//! Reading the project's TOML files (board description, scenarios) with errors that say where:
//! `FILE:LINE: message`. The parser's spans give every line: its error's span for syntax, type
//! and field mistakes, and for the checks each reader does after parsing, the span of the key
//! as the parsed document holds it ([`TomlFile`], [`TablePlace::key`]) — the text is never
//! searched again for a position the parser already knows.

use anyhow::{Result, anyhow};
use serde::de::DeserializeOwned;
use toml::Spanned;
use toml::de::{DeTable, DeValue};

/// 1-based line of a byte offset in `text`.
pub fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

/// A parse error as `FILE:LINE: message`.
fn located(text: &str, file: &str, e: &toml::de::Error) -> anyhow::Error {
    let line = e
        .span()
        .map(|s| format!(":{}", line_of(text, s.start)))
        .unwrap_or_default();
    anyhow!("{file}{line}: {}", e.message().trim_end())
}

/// Deserialize `text`; a parse error reads `FILE:LINE: message`.
pub fn parse<T: DeserializeOwned>(text: &str, file: &str) -> Result<T> {
    toml::from_str(text).map_err(|e| located(text, file, &e))
}

/// A file parsed once into the parser's spanned document: deserialized into the reader's
/// types, and kept for the places of its tables and keys.
pub struct TomlFile<'a> {
    text: &'a str,
    file: &'a str,
    root: Spanned<DeTable<'a>>,
}

impl<'a> TomlFile<'a> {
    /// Parse `text`; `file` names it in messages.
    pub fn parse(text: &'a str, file: &'a str) -> Result<Self> {
        let root = DeTable::parse(text).map_err(|e| located(text, file, &e))?;
        Ok(Self { text, file, root })
    }

    /// The document as the reader's type (unknown fields and wrong types are errors here).
    pub fn deserialize<T: DeserializeOwned>(&self) -> Result<T> {
        T::deserialize(toml::de::Deserializer::from(self.root.clone()))
            .map_err(|e| located(self.text, self.file, &e))
    }

    /// The top level of the file, for its own keys.
    pub fn top(&self, what: impl Into<String>) -> TablePlace<'_> {
        self.place(self.root.span().start, Some(self.root.get_ref()), what)
    }

    /// The table at `path` (`["part", "ADXL210"]` is `[part.ADXL210]`); the file's start, with
    /// no keys, when it is not written.
    pub fn table(&self, path: &[&str], what: impl Into<String>) -> TablePlace<'_> {
        let mut at = self.root.span().start;
        let mut table = Some(self.root.get_ref());
        for key in path {
            match table.and_then(|t| t.get(*key)) {
                Some(v) => {
                    at = v.span().start;
                    table = match v.get_ref() {
                        DeValue::Table(t) => Some(t),
                        _ => None,
                    };
                }
                None => return self.place(0, None, what),
            }
        }
        self.place(at, table, what)
    }

    /// The tables `[[key]]`, in the file's order.
    pub fn array_tables(&self, key: &str) -> &[Spanned<DeValue<'a>>] {
        match self.root.get_ref().get(key).map(Spanned::get_ref) {
            Some(DeValue::Array(a)) => a,
            _ => &[],
        }
    }

    /// The place of a table found with [`Self::array_tables`].
    pub fn value_place<'d>(
        &'d self,
        v: &'d Spanned<DeValue<'d>>,
        what: impl Into<String>,
    ) -> TablePlace<'d> {
        let keys = match v.get_ref() {
            DeValue::Table(t) => Some(t),
            _ => None,
        };
        self.place(v.span().start, keys, what)
    }

    fn place<'d>(
        &'d self,
        start: usize,
        keys: Option<&'d DeTable<'d>>,
        what: impl Into<String>,
    ) -> TablePlace<'d> {
        TablePlace {
            text: self.text,
            file: self.file,
            start,
            keys,
            what: what.into(),
        }
    }
}

/// A table of a file, for messages: `FILE:LINE: what` at the table's first line (`Display`)
/// or at one of its keys' lines ([`TablePlace::key`]).
pub struct TablePlace<'a> {
    text: &'a str,
    file: &'a str,
    start: usize,
    keys: Option<&'a DeTable<'a>>,
    what: String,
}

impl TablePlace<'_> {
    /// `FILE:LINE` of the line where `key` is written in this table (the table's line when it
    /// is not: a default).
    pub fn key_line(&self, key: &str) -> String {
        let at = self
            .keys
            .and_then(|t| t.get_key_value(key))
            .map_or(self.start, |(k, _)| k.span().start);
        format!("{}:{}", self.file, line_of(self.text, at))
    }

    /// `FILE:LINE: what` at the line where `key` is written (the table's line if it is not).
    pub fn key(&self, key: &str) -> String {
        format!("{}: {}", self.key_line(key), self.what)
    }
}

impl std::fmt::Display for TablePlace<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let line = line_of(self.text, self.start);
        write!(f, "{}:{line}: {}", self.file, self.what)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_key_is_found_on_its_own_line_inside_its_table() {
        let text = "[a]\nx = 1\n\n[b]\n  gain  = 2\ngains = 3\n# y = 0\n[c]\ny = 4\n[[d]]\nz = 1\n[[d]]\n\nz = 2\n";
        let doc = TomlFile::parse(text, "f.toml").unwrap();
        let b = doc.table(&["b"], "b");
        assert_eq!(b.key_line("gain"), "f.toml:5");
        assert_eq!(b.key_line("gains"), "f.toml:6");
        // Not in the table (a comment does not count, nor another table): the table's line.
        assert_eq!(b.key_line("y"), "f.toml:4");
        assert_eq!(b.key_line("x"), "f.toml:4");
        assert_eq!(doc.table(&["c"], "c").key_line("y"), "f.toml:9");
        let d: Vec<String> = doc
            .array_tables("d")
            .iter()
            .map(|t| doc.value_place(t, "d").key_line("z"))
            .collect();
        assert_eq!(d, ["f.toml:11", "f.toml:14"]);
        // A table not written: the file's first line.
        assert_eq!(doc.table(&["e"], "e").key_line("x"), "f.toml:1");
        let text = "[p.one]\nk = 1\n[p.two]\n\nk = 2\n";
        let doc = TomlFile::parse(text, "f.toml").unwrap();
        assert_eq!(doc.table(&["p", "two"], "two").key_line("k"), "f.toml:5");
        assert_eq!(doc.table(&["p", "two"], "two").to_string(), "f.toml:3: two");
    }

    #[test]
    fn a_parse_error_names_the_file_and_the_line() {
        let e = TomlFile::parse("a = 1\nb = \n", "f.toml").err().unwrap();
        assert!(e.to_string().starts_with("f.toml:2: "), "{e}");
        #[derive(serde::Deserialize, Debug)]
        #[serde(deny_unknown_fields)]
        #[allow(dead_code)]
        struct A {
            a: u32,
        }
        let doc = TomlFile::parse("a = 1\n\nb = 2\n", "f.toml").unwrap();
        let e = doc.deserialize::<A>().unwrap_err();
        assert!(e.to_string().starts_with("f.toml:3: "), "{e}");
    }
}
