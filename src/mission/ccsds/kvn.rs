//! KVN (keyword = value notation) lexing and keyword blocks shared by the OEM and AEM readers.
//!
//! A KVN line is blank, a `COMMENT` line, `KEYWORD = value`, a block marker (`META_START`,
//! `DATA_STOP`, …) or a data line (whitespace-separated fields). Keywords are upper case
//! (`[A-Z0-9_]`); a value may end in a unit in brackets (`[km]`), which is dropped. A block of
//! keywords (header, META, covariance) is checked against the keyword table of the message
//! type and version: an unknown keyword, a keyword of another version, a repeated keyword or
//! an empty value is an error naming its line.

use std::path::Path;

use crate::mission::MissionError;

/// One classified KVN line (trimmed).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Line<'a> {
    Blank,
    Comment,
    Keyword(&'a str, &'a str),
    Other(&'a str),
}

/// Classify one raw line.
pub(super) fn classify(raw: &str) -> Line<'_> {
    let t = raw.trim();
    if t.is_empty() {
        Line::Blank
    } else if t == "COMMENT" || t.starts_with("COMMENT ") || t.starts_with("COMMENT\t") {
        Line::Comment
    } else if let Some((k, v)) = t.split_once('=') {
        let v = v.trim();
        let v = match (v.ends_with(']'), v.rfind('[')) {
            (true, Some(i)) => v[..i].trim_end(),
            _ => v,
        };
        Line::Keyword(k.trim(), v)
    } else {
        Line::Other(t)
    }
}

/// Error naming file, line and field.
pub(super) fn err(path: &Path, line: usize, field: &str, message: impl Into<String>) -> MissionError {
    MissionError::Ccsds {
        path: path.to_path_buf(),
        line,
        field: field.to_string(),
        message: message.into(),
    }
}

/// A keyword allowed in a block: name, first and last version (inclusive) it belongs to, and
/// what to say when it appears in another version.
#[derive(Debug, Clone, Copy)]
pub(super) struct Key {
    pub name: &'static str,
    pub from: u8,
    pub to: u8,
    pub note: &'static str,
}

/// A keyword present in every version.
pub(super) const fn any(name: &'static str) -> Key {
    Key {
        name,
        from: 1,
        to: 9,
        note: "",
    }
}

/// A keyword of versions `from..=to` only.
pub(super) const fn only(name: &'static str, from: u8, to: u8, note: &'static str) -> Key {
    Key { name, from, to, note }
}

/// One `KEYWORD = value` entry of a block.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Entry {
    pub key: String,
    pub value: String,
    pub line: usize,
}

/// A block of keywords (header, META or covariance), with the line that opened it.
#[derive(Debug, Clone)]
pub(super) struct Block {
    /// Line of the block's first keyword or marker (`CCSDS_*_VERS`, `META_START`, ...).
    pub line: usize,
    /// "header", "META block", "covariance block": used in messages.
    pub what: &'static str,
    pub entries: Vec<Entry>,
}

/// What a block's keywords are checked against: the keyword `table`, the message `kind` (e.g.
/// "OEM") and `version` (used in messages), and the file they come from.
#[derive(Debug, Clone, Copy)]
pub struct Grammar<'a> {
    pub table: &'a [Key],
    pub kind: &'a str,
    pub version: u8,
    pub path: &'a Path,
}

impl Block {
    pub fn new(line: usize, what: &'static str) -> Self {
        Self {
            line,
            what,
            entries: Vec::new(),
        }
    }

    /// Add an entry after checking it against the grammar's keyword table for its version:
    /// unknown, wrong-version, repeated keywords and empty values are errors.
    pub fn push(&mut self, key: &str, value: &str, line: usize, g: &Grammar) -> Result<(), MissionError> {
        let Grammar {
            table,
            kind,
            version,
            path,
        } = *g;
        let Some(k) = table.iter().find(|k| k.name == key) else {
            let hint = if key.bytes().any(|b| b.is_ascii_lowercase()) {
                " (keywords are upper case)"
            } else {
                ""
            };
            return Err(err(
                path,
                line,
                key,
                format!(
                    "unknown keyword in the {} of an {kind} (version {version}.0){hint}",
                    self.what
                ),
            ));
        };
        if version < k.from || version > k.to {
            let range = if k.to >= 9 {
                format!("version {}.0 and later", k.from)
            } else if k.from == k.to {
                format!("version {}.0 only", k.from)
            } else {
                format!("versions {}.0 to {}.0", k.from, k.to)
            };
            let note = if k.note.is_empty() {
                String::new()
            } else {
                format!("; {}", k.note)
            };
            return Err(err(
                path,
                line,
                key,
                format!("not allowed in {kind} version {version}.0 (a keyword of {range}{note})"),
            ));
        }
        if let Some(prev) = self.get(key) {
            return Err(err(
                path,
                line,
                key,
                format!("repeated keyword (first given on line {})", prev.line),
            ));
        }
        if value.is_empty() {
            return Err(err(path, line, key, "empty value"));
        }
        self.entries.push(Entry {
            key: key.to_string(),
            value: value.to_string(),
            line,
        });
        Ok(())
    }

    pub fn get(&self, key: &str) -> Option<&Entry> {
        self.entries.iter().find(|e| e.key == key)
    }

    /// A mandatory keyword; missing is an error at the block's first line.
    pub fn need(&self, key: &str, path: &Path) -> Result<&Entry, MissionError> {
        self.get(key).ok_or_else(|| {
            err(
                path,
                self.line,
                key,
                format!(
                    "mandatory keyword {key} missing in the {} starting on this line",
                    self.what
                ),
            )
        })
    }

    /// A keyword required because of another one (`why`), missing: error at the block's line.
    pub fn need_because(&self, key: &str, why: &str, path: &Path) -> Result<&Entry, MissionError> {
        self.get(key).ok_or_else(|| {
            err(
                path,
                self.line,
                key,
                format!(
                    "keyword {key} missing in the {} starting on this line ({why})",
                    self.what
                ),
            )
        })
    }
}

/// The message version from the first keyword line (`CCSDS_OEM_VERS = 2.0`): its major number
/// (accepted: `allowed`), the text, and the line.
pub(super) fn version(text: &str, key: &str, allowed: &[u8], path: &Path) -> Result<(u8, String, usize), MissionError> {
    for (i, raw) in text.lines().enumerate() {
        match classify(raw) {
            Line::Blank | Line::Comment => continue,
            Line::Keyword(k, v) if k == key => {
                let n = v
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.fract() == 0.0 && *x >= 1.0 && *x <= 9.0);
                return match n.map(|x| x as u8) {
                    Some(n) if allowed.contains(&n) => Ok((n, v.to_string(), i + 1)),
                    _ => Err(err(
                        path,
                        i + 1,
                        key,
                        format!(
                            "unsupported version `{v}` (supported: {})",
                            allowed.iter().map(|a| format!("{a}.0")).collect::<Vec<_>>().join(", ")
                        ),
                    )),
                };
            }
            _ => return Err(err(path, i + 1, key, format!("the first keyword must be {key}"))),
        }
    }
    Err(err(path, 1, key, format!("empty file: no {key}")))
}

/// The first whitespace-separated word of a line (the field named for a misplaced line).
pub(super) fn first_word(t: &str) -> &str {
    t.split_whitespace().next().unwrap_or(t)
}

/// Parse a finite number of a data line (field name for messages).
pub(super) fn number(s: &str, path: &Path, line: usize, field: &str) -> Result<f64, MissionError> {
    match s.parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(x),
        _ => Err(MissionError::NotFinite {
            path: path.to_path_buf(),
            line,
            field: field.to_string(),
            value: s.to_string(),
        }),
    }
}

/// `INTERPOLATION_DEGREE`, when given, is a whole number (OEM and AEM metadata alike).
pub(super) fn check_interpolation_degree(meta: &Block, path: &Path) -> Result<(), MissionError> {
    if let Some(e) = meta.get("INTERPOLATION_DEGREE") {
        if e.value.parse::<u32>().is_err() {
            return Err(err(
                path,
                e.line,
                "INTERPOLATION_DEGREE",
                format!("`{}` is not a whole number", e.value),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_are_classified() {
        assert_eq!(classify("  "), Line::Blank);
        assert_eq!(classify("COMMENT x = 1"), Line::Comment);
        assert_eq!(classify("COMMENT"), Line::Comment);
        assert_eq!(classify("A = b [km]"), Line::Keyword("A", "b"));
        assert_eq!(classify("COMMENTARY = 1"), Line::Keyword("COMMENTARY", "1"));
        assert_eq!(classify(" META_START "), Line::Other("META_START"));
    }

    #[test]
    fn blocks_reject_unknown_repeated_and_other_version_keys() {
        let t = [any("A"), only("B", 2, 9, "new in 2")];
        let p = Path::new("f");
        let mut b = Block::new(3, "header");
        let g = Grammar {
            table: &t,
            kind: "OEM",
            version: 1,
            path: p,
        };
        b.push("A", "1", 4, &g).unwrap();
        let e = b.push("A", "2", 5, &g).unwrap_err().to_string();
        assert!(e.contains("f:5: field `A`") && e.contains("line 4"), "{e}");
        let e = b.push("B", "2", 6, &g).unwrap_err().to_string();
        assert!(e.contains("f:6: field `B`") && e.contains("2.0 and later"), "{e}");
        let e = b.push("C", "2", 7, &g).unwrap_err().to_string();
        assert!(e.contains("f:7: field `C`: unknown keyword"), "{e}");
        let e = b.need("B", p).unwrap_err().to_string();
        assert!(e.contains("f:3: field `B`"), "{e}");
    }
}
