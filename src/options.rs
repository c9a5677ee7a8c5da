//! Self-documenting options, as PHANTOM's `read_options`/`write_options`: each module lists its
//! options once, in an [`Options::visit`] method, and that one list
//! - reads a scene file, checking each value's type and range (errors name the key, the value and
//!   the line, or the `--set` that gave it);
//! - writes a complete scene file with every value filled in and a comment saying what it is and
//!   what it may be;
//! - takes `--set key=value` overrides from the command line.
//!
//! Keys the list does not visit are errors, so a misspelt option never passes silently.

use std::collections::HashSet;
use std::fmt;
use std::fmt::Write as _;
use toml_edit::{Document, Item, Table, Value};

/// A module's options: visit each one with its key, current value, allowed range and meaning.
pub trait Options {
    fn visit(&mut self, v: &mut Visitor);
}

/// A physics module's own section of a scene file, `[name]`: the module reads and writes its
/// keys (with their ranges and comments), and a scene lists the sections of the modules it uses
/// (`Scene::sections`), so a new module's options need no edit of the scene-file code.
pub trait Section: Send + Sync {
    /// The section's name: `[name]`.
    fn name(&self) -> &'static str;
    /// Its one-line comment in a written scene file.
    fn doc(&self) -> &'static str;
    /// Visits its keys (the section is already open).
    fn visit(&mut self, v: &mut Visitor);
}

/// Everything wrong with a scene file, one line per fault.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct OptionsError(pub Vec<String>);

impl fmt::Display for OptionsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0.join("\n"))
    }
}

impl std::error::Error for OptionsError {}

/// Allowed values of a real option.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    lo: f64,
    lo_open: bool,
    hi: f64,
    hi_open: bool,
}

impl Range {
    /// Any finite value.
    pub const ANY: Range = Range {
        lo: f64::NEG_INFINITY,
        lo_open: true,
        hi: f64::INFINITY,
        hi_open: true,
    };
    /// x > 0.
    pub const POSITIVE: Range = Range::above(0.0);
    /// x ≥ 0.
    pub const NON_NEGATIVE: Range = Range::at_least(0.0);

    pub const fn above(lo: f64) -> Range {
        Range {
            lo,
            lo_open: true,
            ..Range::ANY
        }
    }
    pub const fn at_least(lo: f64) -> Range {
        Range {
            lo,
            lo_open: false,
            ..Range::ANY
        }
    }
    /// [lo, hi].
    pub const fn closed(lo: f64, hi: f64) -> Range {
        Range {
            lo,
            lo_open: false,
            hi,
            hi_open: false,
        }
    }
    /// (lo, hi].
    pub const fn open_closed(lo: f64, hi: f64) -> Range {
        Range {
            lo,
            lo_open: true,
            hi,
            hi_open: false,
        }
    }
    /// (lo, hi).
    pub const fn open(lo: f64, hi: f64) -> Range {
        Range {
            lo,
            lo_open: true,
            hi,
            hi_open: true,
        }
    }
    /// Also allow +∞ (e.g. "no limit").
    pub const fn or_infinite(self) -> Range {
        Range {
            hi: f64::INFINITY,
            hi_open: false,
            ..self
        }
    }

    pub fn contains(&self, x: f64) -> bool {
        let above = if self.lo_open {
            x > self.lo
        } else {
            x >= self.lo
        };
        let below = if self.hi_open {
            x < self.hi
        } else {
            x <= self.hi
        };
        above && below && !x.is_nan()
    }
}

impl fmt::Display for Range {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (lo_inf, hi_inf) = (self.lo == f64::NEG_INFINITY, self.hi == f64::INFINITY);
        match (lo_inf, hi_inf) {
            (true, true) => write!(f, "any finite number"),
            (false, true) if self.hi_open => {
                write!(f, "{} {}", if self.lo_open { ">" } else { "≥" }, self.lo)
            }
            (true, false) => write!(f, "{} {}", if self.hi_open { "<" } else { "≤" }, self.hi),
            _ => write!(
                f,
                "in {}{}, {}{}",
                if self.lo_open { "(" } else { "[" },
                self.lo,
                if hi_inf {
                    "inf".to_string()
                } else {
                    self.hi.to_string()
                },
                if self.hi_open { ")" } else { "]" }
            ),
        }
    }
}

/// A parsed scene file and the command-line overrides that take precedence over it.
pub struct Source {
    /// The file name used in messages ("sod.toml"), or a description ("built-in scene sod").
    pub name: String,
    doc: Document<String>,
    overrides: Vec<Override>,
}

struct Override {
    path: Vec<String>,
    value: Value,
    /// "--set key=value" as typed, for messages.
    typed: String,
}

impl Source {
    /// Parses TOML text; a syntax error names the file and the line.
    pub fn parse(name: &str, text: &str) -> Result<Source, OptionsError> {
        let doc = Document::parse(text.to_string()).map_err(|e| {
            let line = e.span().map(|s| line_of(text, s.start));
            OptionsError(vec![format!(
                "{name}{}: {}",
                line.map_or(String::new(), |l| format!(" line {l}")),
                e.message()
            )])
        })?;
        Ok(Source {
            name: name.into(),
            doc,
            overrides: Vec::new(),
        })
    }

    /// Adds `key=value` overrides (from `--set`). The value is read as TOML (`0.3`, `true`,
    /// `[1, 2]`, `"text"`); anything that is not valid TOML is taken as a string, so
    /// `--set hydro.kernel=cubic` works unquoted.
    pub fn with_overrides(mut self, sets: &[String]) -> Result<Source, OptionsError> {
        let mut errors = Vec::new();
        for typed in sets {
            let Some((key, value)) = typed.split_once('=') else {
                errors.push(format!(
                    "--set {typed}: expected key=value, e.g. --set time.t_end=0.1"
                ));
                continue;
            };
            let key = key.trim();
            let path: Vec<String> = key.split('.').map(|s| s.trim().to_string()).collect();
            if path.iter().any(|p| p.is_empty()) {
                errors.push(format!("--set {typed}: '{key}' is not a key"));
                continue;
            }
            let value = value.trim();
            let value = value
                .parse::<Value>()
                .unwrap_or_else(|_| Value::from(value.to_string()));
            self.overrides.push(Override {
                path,
                value: value.decorated("", ""),
                typed: format!("--set {typed}"),
            });
        }
        if errors.is_empty() {
            Ok(self)
        } else {
            Err(OptionsError(errors))
        }
    }

    /// The top-level string `key`, if present (e.g. which built-in scene a file starts from),
    /// with overrides applied.
    pub fn top_level_str(&self, key: &str) -> Option<String> {
        if let Some(o) = self.overrides.iter().rev().find(|o| o.path == [key]) {
            return o.value.as_str().map(str::to_string);
        }
        self.doc.as_table().get(key)?.as_str().map(str::to_string)
    }

    /// Reads `options` from this source: every error is collected, and keys nobody visited are
    /// errors too.
    pub fn read(&self, options: &mut dyn Options) -> Result<(), OptionsError> {
        let mut v = Visitor {
            mode: Mode::Read {
                source: self,
                visited: HashSet::new(),
                used_overrides: vec![false; self.overrides.len()],
            },
            path: Vec::new(),
            errors: Vec::new(),
        };
        options.visit(&mut v);
        let Mode::Read {
            visited,
            used_overrides,
            ..
        } = v.mode
        else {
            unreachable!()
        };
        let mut errors = v.errors;
        let mut unknown = Vec::new();
        unknown_keys(self.doc.as_table(), &mut Vec::new(), &visited, &mut unknown);
        for (path, span) in unknown {
            let (parent, key) = path.split_at(path.len() - 1);
            errors.push(format!(
                "{}{}: unknown key '{}'{}",
                self.name,
                span.map_or(String::new(), |s| format!(
                    " line {}",
                    line_of(self.doc.raw(), s.start)
                )),
                path.join("."),
                hint(&visited, parent, key[0].as_str())
            ));
        }
        for (o, used) in self.overrides.iter().zip(used_overrides) {
            if !used {
                let parent = &o.path[..o.path.len() - 1];
                errors.push(format!(
                    "{}: unknown key '{}'{}",
                    o.typed,
                    o.path.join("."),
                    hint(&visited, parent, &o.path[o.path.len() - 1])
                ));
            }
        }
        if errors.is_empty() {
            Ok(())
        } else {
            Err(OptionsError(errors))
        }
    }
}

/// Writes `options` as a complete, commented scene file.
pub fn write(options: &mut dyn Options, heading: &str) -> String {
    let mut v = Visitor {
        mode: Mode::Write {
            out: String::new(),
            pending_section: None,
        },
        path: Vec::new(),
        errors: Vec::new(),
    };
    if let Mode::Write { out, .. } = &mut v.mode {
        for line in heading.lines() {
            let _ = writeln!(out, "# {line}");
        }
    }
    options.visit(&mut v);
    match v.mode {
        Mode::Write { out, .. } => out,
        Mode::Read { .. } => unreachable!(),
    }
}

/// The `--set` of the key at `full`, if any, marking every one of them used (the last wins; the
/// earlier ones were read too).
fn take_override<'a>(
    source: &'a Source,
    used: &mut [bool],
    full: &[String],
) -> Option<&'a Override> {
    let last = source.overrides.iter().rposition(|o| o.path == full)?;
    for (k, o) in source.overrides.iter().enumerate() {
        if o.path == full {
            used[k] = true;
        }
    }
    Some(&source.overrides[last])
}

fn line_of(text: &str, byte: usize) -> usize {
    text.as_bytes()[..byte.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

fn known_keys(visited: &HashSet<String>, parent: &[String]) -> Vec<String> {
    let prefix = if parent.is_empty() {
        String::new()
    } else {
        parent.join(".") + "."
    };
    let mut keys: Vec<String> = visited
        .iter()
        .filter_map(|k| k.strip_prefix(&prefix))
        .map(|rest| rest.split('.').next().unwrap_or(rest).to_string())
        .collect::<HashSet<_>>()
        .into_iter()
        .collect();
    keys.sort();
    keys
}

/// What to say of an unknown `key` under `parent`: a section given a value is named as one
/// (`--set setup=5`), else the near misses and the keys there.
fn hint(visited: &HashSet<String>, parent: &[String], key: &str) -> String {
    let mut inside = parent.to_vec();
    inside.push(key.to_string());
    if let Some(first) = known_keys(visited, &inside).first() {
        return format!(
            " ('{}' is a section of keys, not a value: set one of them, such as '{}.{first}')",
            inside.join("."),
            inside.join(".")
        );
    }
    known_hint(key, &known_keys(visited, parent))
}

fn known_hint(key: &str, known: &[String]) -> String {
    if known.is_empty() {
        return String::new();
    }
    // A near miss (one edit away, or the same apart from case/separators) is named first.
    let close = known.iter().find(|k| {
        let norm = |s: &str| s.to_lowercase().replace(['-', '_'], "");
        norm(k) == norm(key) || edit_distance(k, key) <= 2
    });
    let list = known.join(", ");
    match close {
        Some(c) => format!(" (did you mean '{c}'? keys here: {list})"),
        None => format!(" (keys here: {list})"),
    }
}

fn edit_distance(a: &str, b: &str) -> usize {
    let (a, b): (Vec<char>, Vec<char>) = (a.chars().collect(), b.chars().collect());
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for i in 1..=a.len() {
        let mut prev = row[0];
        row[0] = i;
        for j in 1..=b.len() {
            let cur = row[j];
            row[j] = (row[j] + 1)
                .min(row[j - 1] + 1)
                .min(prev + usize::from(a[i - 1] != b[j - 1]));
            prev = cur;
        }
    }
    row[b.len()]
}

/// Collects the dotted paths of leaf keys (and tables nobody asked for) that were not visited.
fn unknown_keys(
    table: &Table,
    path: &mut Vec<String>,
    visited: &HashSet<String>,
    out: &mut Vec<(Vec<String>, Option<std::ops::Range<usize>>)>,
) {
    for (key, item) in table.iter() {
        path.push(key.to_string());
        let dotted = path.join(".");
        let span = table.key(key).and_then(|k| k.span());
        match item {
            Item::Table(t)
                if visited
                    .iter()
                    .any(|v| v.starts_with(&(dotted.clone() + "."))) =>
            {
                unknown_keys(t, path, visited, out)
            }
            Item::ArrayOfTables(a)
                if visited
                    .iter()
                    .any(|v| v.starts_with(&(dotted.clone() + "."))) =>
            {
                for (i, t) in a.iter().enumerate() {
                    path.push(i.to_string());
                    unknown_keys(t, path, visited, out);
                    path.pop();
                }
            }
            Item::Value(Value::InlineTable(t))
                if visited
                    .iter()
                    .any(|v| v.starts_with(&(dotted.clone() + "."))) =>
            {
                for (k, _) in t.iter() {
                    path.push(k.to_string());
                    if !visited.contains(&path.join(".")) {
                        out.push((path.clone(), t.key(k).and_then(|k| k.span())));
                    }
                    path.pop();
                }
            }
            _ if visited.contains(&dotted) => {}
            _ => out.push((path.clone(), span.or_else(|| item.span()))),
        }
        path.pop();
    }
}

enum Mode<'a> {
    Read {
        source: &'a Source,
        visited: HashSet<String>,
        used_overrides: Vec<bool>,
    },
    Write {
        out: String,
        /// A section header not written yet (written before its first key, so empty sections
        /// leave nothing behind).
        pending_section: Option<String>,
    },
}

/// Walks a module's options in one of two modes, reading or writing. Modules call the typed
/// methods; each takes the key, the value to fill in (or write), its range and a description.
pub struct Visitor<'a> {
    mode: Mode<'a>,
    path: Vec<String>,
    errors: Vec<String>,
}

/// Where a value came from, for messages.
struct Found<'s> {
    value: &'s Value,
    location: String,
}

impl<'a> Visitor<'a> {
    /// True when reading a file (modules may skip work that only matters when writing).
    pub fn is_reading(&self) -> bool {
        matches!(self.mode, Mode::Read { .. })
    }

    fn dotted(&self, key: &str) -> String {
        let mut p = self.path.join(".");
        if !p.is_empty() {
            p.push('.');
        }
        p.push_str(key);
        p
    }

    /// Marks `key` as known and returns its value, if the file or an override gives one.
    fn lookup(&mut self, key: &str) -> Option<Found<'a>> {
        let dotted = self.dotted(key);
        let mut full = self.path.clone();
        full.push(key.to_string());
        let Mode::Read {
            source,
            visited,
            used_overrides,
        } = &mut self.mode
        else {
            return None;
        };
        let source: &'a Source = source;
        visited.insert(dotted);
        if let Some(o) = take_override(source, used_overrides, &full) {
            return Some(Found {
                value: &o.value,
                location: o.typed.clone(),
            });
        }
        let value = find_value(source.doc.as_table(), &full)?;
        Some(Found {
            value,
            location: location(source, value.span()),
        })
    }

    fn error(&mut self, found: &Found, key: &str, what: String) {
        let dotted = self.dotted(key);
        let shown = found.value.to_string();
        self.errors.push(format!(
            "{}: {dotted} = {}: {what}",
            found.location,
            shown.trim()
        ));
    }

    fn emit(&mut self, key: &str, value: String, doc: &str) {
        if let Mode::Write {
            out,
            pending_section,
        } = &mut self.mode
        {
            if let Some(header) = pending_section.take() {
                out.push_str(&header);
            }
            let line = format!("{key} = {value}");
            if doc.is_empty() {
                let _ = writeln!(out, "{line}");
            } else {
                let _ = writeln!(out, "{line:<28} # {doc}");
            }
        }
    }

    /// A real number in `range`.
    pub fn real(&mut self, key: &str, value: &mut f64, range: Range, doc: &str) {
        if let Some(found) = self.lookup(key) {
            match number(found.value) {
                Some(x) if range.contains(x) => *value = x,
                Some(_) => self.error(&found, key, format!("out of range: must be {range}")),
                None => self.error(&found, key, "expected a number".into()),
            }
        }
        let doc = format!("{doc} [{range}]");
        self.emit(key, real_text(*value), &doc);
    }

    /// A real number, or the string "default" for `None` (a default that depends on other
    /// options, named in `doc`).
    pub fn optional_real(&mut self, key: &str, value: &mut Option<f64>, range: Range, doc: &str) {
        if let Some(found) = self.lookup(key) {
            match (number(found.value), found.value.as_str()) {
                (Some(x), _) if range.contains(x) => *value = Some(x),
                (Some(_), _) => self.error(&found, key, format!("out of range: must be {range}")),
                (None, Some("default")) => *value = None,
                _ => self.error(&found, key, "expected a number or \"default\"".into()),
            }
        }
        let text = value.map_or("\"default\"".to_string(), real_text);
        self.emit(key, text, &format!("{doc} [{range}, or \"default\"]"));
    }

    /// A whole number in [min, max].
    pub fn count(&mut self, key: &str, value: &mut usize, min: usize, max: usize, doc: &str) {
        if let Some(found) = self.lookup(key) {
            match found.value.as_integer() {
                Some(x) if x >= min as i64 && x <= max as i64 => *value = x as usize,
                Some(_) => self.error(
                    &found,
                    key,
                    format!("out of range: must be a whole number in [{min}, {max}]"),
                ),
                None => self.error(&found, key, "expected a whole number".into()),
            }
        }
        self.emit(key, value.to_string(), &format!("{doc} [{min} to {max}]"));
    }

    pub fn flag(&mut self, key: &str, value: &mut bool, doc: &str) {
        if let Some(found) = self.lookup(key) {
            match found.value.as_bool() {
                Some(b) => *value = b,
                None => self.error(&found, key, "expected true or false".into()),
            }
        }
        self.emit(key, value.to_string(), doc);
    }

    /// Free text.
    pub fn text(&mut self, key: &str, value: &mut String, doc: &str) {
        if let Some(found) = self.lookup(key) {
            match found.value.as_str() {
                Some(s) => *value = s.to_string(),
                None => self.error(&found, key, "expected a string in quotes".into()),
            }
        }
        let quoted = Value::from(value.as_str()).to_string();
        self.emit(key, quoted.trim().to_string(), doc);
    }

    /// The name outputs are written under (NAME_00042.png, NAME.png): a non-empty file name of
    /// letters, digits, - and _.
    pub fn file_name(&mut self, key: &str, value: &mut String, doc: &str) {
        self.text(key, value, doc);
        if self.is_reading()
            && (value.is_empty()
                || !value
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_'))
        {
            self.invalid(
                key,
                &format!("'{value}' must be a non-empty file name of letters, digits, - and _"),
            );
        }
    }

    /// A list of 1 to `max_len` strings.
    pub fn texts(&mut self, key: &str, value: &mut Vec<String>, max_len: usize, doc: &str) {
        if let Some(found) = self.lookup(key) {
            let xs: Option<Vec<String>> = found
                .value
                .as_array()
                .and_then(|a| a.iter().map(|v| v.as_str().map(str::to_string)).collect());
            match xs {
                Some(xs) if !xs.is_empty() && xs.len() <= max_len => *value = xs,
                _ => self.error(
                    &found,
                    key,
                    format!("expected a list of 1 to {max_len} strings in quotes"),
                ),
            }
        }
        let items: Vec<String> = value
            .iter()
            .map(|s| Value::from(s.as_str()).to_string().trim().to_string())
            .collect();
        self.emit(key, format!("[{}]", items.join(", ")), doc);
    }

    /// One of a fixed set of named values.
    pub fn choice<T: Copy + PartialEq>(
        &mut self,
        key: &str,
        value: &mut T,
        choices: &[(&str, T)],
        doc: &str,
    ) {
        let names: Vec<&str> = choices.iter().map(|c| c.0).collect();
        if let Some(found) = self.lookup(key) {
            match found.value.as_str() {
                Some(s) => match choices.iter().find(|c| c.0 == s) {
                    Some(c) => *value = c.1,
                    None => self.error(
                        &found,
                        key,
                        format!("unknown value: must be one of {}", names.join(", ")),
                    ),
                },
                None => self.error(
                    &found,
                    key,
                    format!("expected a string: one of {}", names.join(", ")),
                ),
            }
        }
        let current = choices.iter().find(|c| c.1 == *value).map_or("?", |c| c.0);
        self.emit(
            key,
            format!("\"{current}\""),
            &format!("{doc} [{}]", names.join(", ")),
        );
    }

    /// A fixed-length list of reals, each in `range`.
    pub fn reals<const N: usize>(
        &mut self,
        key: &str,
        value: &mut [f64; N],
        range: Range,
        doc: &str,
    ) {
        if let Some(found) = self.lookup(key) {
            match real_array::<N>(found.value) {
                Some(xs) if xs.iter().all(|&x| range.contains(x)) => *value = xs,
                Some(_) => self.error(
                    &found,
                    key,
                    format!("out of range: every element must be {range}"),
                ),
                None => self.error(&found, key, format!("expected a list of {N} numbers")),
            }
        }
        let text = format!("[{}]", value.map(real_text).join(", "));
        self.emit(key, text, &format!("{doc} [{range} each]"));
    }

    /// A list of 1 to `max_len` reals, each in `range` (one per dust species, say).
    pub fn real_list(
        &mut self,
        key: &str,
        value: &mut Vec<f64>,
        range: Range,
        max_len: usize,
        doc: &str,
    ) {
        if let Some(found) = self.lookup(key) {
            let xs: Option<Vec<f64>> = found
                .value
                .as_array()
                .and_then(|a| a.iter().map(number).collect());
            match xs {
                Some(xs) if xs.is_empty() || xs.len() > max_len => self.error(
                    &found,
                    key,
                    format!("expected 1 to {max_len} numbers, got {}", xs.len()),
                ),
                Some(xs) if xs.iter().all(|&x| range.contains(x)) => *value = xs,
                Some(_) => self.error(
                    &found,
                    key,
                    format!("out of range: every element must be {range}"),
                ),
                None => self.error(&found, key, "expected a list of numbers".into()),
            }
        }
        self.emit(
            key,
            list_text(value),
            &format!("{doc} [{range} each, 1 to {max_len}]"),
        );
    }

    /// A list of 1 to `max_len` finite reals, or the string `none_word` for `None`.
    pub fn optional_real_list(
        &mut self,
        key: &str,
        value: &mut Option<Vec<f64>>,
        none_word: &str,
        max_len: usize,
        doc: &str,
    ) {
        if let Some(found) = self.lookup(key) {
            let xs: Option<Vec<f64>> = found
                .value
                .as_array()
                .and_then(|a| a.iter().map(number).collect());
            match (xs, found.value.as_str()) {
                (Some(xs), _)
                    if !xs.is_empty()
                        && xs.len() <= max_len
                        && xs.iter().all(|x| x.is_finite()) =>
                {
                    *value = Some(xs)
                }
                (None, Some(s)) if s == none_word => *value = None,
                _ => self.error(
                    &found,
                    key,
                    format!("expected a list of 1 to {max_len} finite numbers or \"{none_word}\""),
                ),
            }
        }
        self.emit(key, optional_list_text(value.as_deref(), none_word), doc);
    }

    /// A fixed-length list of reals, or the string `none_word` for `None`.
    pub fn optional_reals<const N: usize>(
        &mut self,
        key: &str,
        value: &mut Option<[f64; N]>,
        none_word: &str,
        doc: &str,
    ) {
        if let Some(found) = self.lookup(key) {
            match (real_array::<N>(found.value), found.value.as_str()) {
                (Some(xs), _) if xs.iter().all(|x| x.is_finite()) => *value = Some(xs),
                (Some(_), _) => self.error(&found, key, "every element must be finite".into()),
                (None, Some(s)) if s == none_word => *value = None,
                _ => self.error(
                    &found,
                    key,
                    format!("expected a list of {N} numbers or \"{none_word}\""),
                ),
            }
        }
        self.emit(
            key,
            optional_list_text(value.as_ref().map(|v| &v[..]), none_word),
            doc,
        );
    }

    /// A fixed-length list of whole numbers in [min, max].
    pub fn counts<const N: usize>(
        &mut self,
        key: &str,
        value: &mut [usize; N],
        min: usize,
        max: usize,
        doc: &str,
    ) {
        if let Some(found) = self.lookup(key) {
            let xs: Option<Vec<i64>> = found
                .value
                .as_array()
                .filter(|a| a.len() == N)
                .and_then(|a| a.iter().map(|v| v.as_integer()).collect());
            match xs {
                Some(xs) if xs.iter().all(|&x| x >= min as i64 && x <= max as i64) => {
                    for (v, x) in value.iter_mut().zip(xs) {
                        *v = x as usize;
                    }
                }
                Some(_) => self.error(
                    &found,
                    key,
                    format!("out of range: every element must be in [{min}, {max}]"),
                ),
                None => self.error(&found, key, format!("expected a list of {N} whole numbers")),
            }
        }
        let text = format!("[{}]", value.map(|x| x.to_string()).join(", "));
        self.emit(key, text, &format!("{doc} [{min} to {max} each]"));
    }

    /// A `[name]` section: `body` visits its keys.
    pub fn section(&mut self, name: &str, doc: &str, body: impl FnOnce(&mut Visitor<'a>)) {
        self.path.push(name.to_string());
        if let Mode::Write {
            pending_section, ..
        } = &mut self.mode
        {
            let mut header = String::from("\n");
            for line in doc.lines() {
                let _ = writeln!(header, "# {line}");
            }
            let _ = writeln!(header, "[{}]", self.path.join("."));
            *pending_section = Some(header);
        }
        body(self);
        if let Mode::Write {
            pending_section, ..
        } = &mut self.mode
        {
            *pending_section = None;
        }
        self.path.pop();
    }

    /// A list of `[[name]]` sections. When the file has the list, it replaces `items` whole
    /// (each entry starting from `T::default()`); otherwise `items` stay as they are.
    pub fn list<T: Options + Default>(&mut self, name: &str, doc: &str, items: &mut Vec<T>) {
        let dotted = self.dotted(name);
        let mut from_file: Option<usize> = None;
        let mut full = self.path.clone();
        full.push(name.to_string());
        if let Mode::Read {
            source,
            visited,
            used_overrides,
        } = &mut self.mode
            && let Some(o) = take_override(source, used_overrides, &full)
        {
            // `--set NAME=[]`: none. A list of tables cannot be given on the command line.
            visited.insert(dotted.clone());
            match o.value.as_array() {
                Some(a) if a.is_empty() => items.clear(),
                _ => self.errors.push(format!(
                    "{}: {dotted} can only be set to [] (none) on the command line; give \
                     [[{dotted}]] tables in a file",
                    o.typed
                )),
            }
            return;
        }
        if let Mode::Read {
            source, visited, ..
        } = &mut self.mode
        {
            visited.insert(dotted.clone());
            let mut item = source.doc.as_item();
            for part in self.path.iter().chain(std::iter::once(&name.to_string())) {
                match item.as_table().and_then(|t| t.get(part)) {
                    Some(i) => item = i,
                    None => {
                        item = &Item::None;
                        break;
                    }
                }
            }
            match item {
                Item::ArrayOfTables(a) => from_file = Some(a.len()),
                // `NAME = []`: none at all (leaving the tables out keeps the defaults).
                Item::Value(Value::Array(a)) if a.is_empty() => from_file = Some(0),
                Item::None => {}
                other => self.errors.push(format!(
                    "{}{}: {dotted} must be a list of [[{dotted}]] tables (or {dotted} = [] for none)",
                    source.name,
                    other.span().map_or(String::new(), |s| format!(
                        " line {}",
                        line_of(source.doc.raw(), s.start)
                    ))
                )),
            }
        }
        if let Some(n) = from_file {
            items.clear();
            items.resize_with(n, T::default);
        }
        if let Mode::Write { out, .. } = &mut self.mode {
            out.push('\n');
            for line in doc.lines() {
                let _ = writeln!(out, "# {line}");
            }
        }
        for (i, item) in items.iter_mut().enumerate() {
            self.path.push(name.to_string());
            self.path.push(i.to_string());
            if let Mode::Write { out, .. } = &mut self.mode {
                let header = self.path[..self.path.len() - 1].join(".");
                if i > 0 {
                    out.push('\n');
                }
                let _ = writeln!(out, "[[{header}]]");
            }
            item.visit(self);
            self.path.pop();
            self.path.pop();
        }
    }

    /// Writing: `NAME = []` for an empty list of tables, which must stand among the top-level
    /// keys (a key after a `[section]` belongs to it), so callers write it there; an empty list
    /// left out would read back as the defaults. Reading: nothing (`list` reads it).
    pub fn empty_list(&mut self, name: &str, is_empty: bool) {
        if let Mode::Write { out, .. } = &mut self.mode
            && is_empty
        {
            let _ = writeln!(out, "{name} = []");
        }
    }

    /// Records a fault found by a module's own cross-checks (e.g. a scene that cannot run in the
    /// chosen dimension), naming the key.
    pub fn invalid(&mut self, key: &str, message: &str) {
        if self.is_reading() {
            let dotted = self.dotted(key);
            self.errors.push(format!("{dotted}: {message}"));
        }
    }
}

/// The value at a dotted path; a numeric part indexes an array of tables (`render.0.name`), and
/// inline tables are walked like tables.
fn find_value<'d>(table: &'d Table, path: &[String]) -> Option<&'d Value> {
    let (first, rest) = path.split_first()?;
    match (table.get(first)?, rest) {
        (Item::Value(v), []) => Some(v),
        (Item::Table(t), _) => find_value(t, rest),
        (Item::ArrayOfTables(a), [index, rest @ ..]) => {
            find_value(a.get(index.parse::<usize>().ok()?)?, rest)
        }
        (Item::Value(Value::InlineTable(t)), [key]) => t.get(key),
        _ => None,
    }
}

fn location(source: &Source, span: Option<std::ops::Range<usize>>) -> String {
    match span {
        Some(s) => format!(
            "{} line {}",
            source.name,
            line_of(source.doc.raw(), s.start)
        ),
        None => source.name.clone(),
    }
}

fn number(v: &Value) -> Option<f64> {
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
}

fn real_array<const N: usize>(v: &Value) -> Option<[f64; N]> {
    let a = v.as_array().filter(|a| a.len() == N)?;
    let mut out = [0.0; N];
    for (o, x) in out.iter_mut().zip(a.iter()) {
        *o = number(x)?;
    }
    Some(out)
}

/// The shortest text that reads back as the same f64, in TOML syntax.
/// A list of reals as TOML: `[1, 2.5]`.
/// A list's text, or the word that stands for none.
fn optional_list_text(xs: Option<&[f64]>, none_word: &str) -> String {
    xs.map_or_else(|| format!("\"{none_word}\""), list_text)
}

fn list_text(xs: &[f64]) -> String {
    let items: Vec<String> = xs.iter().map(|&x| real_text(x)).collect();
    format!("[{}]", items.join(", "))
}

fn real_text(x: f64) -> String {
    if x == f64::INFINITY {
        "inf".into()
    } else if x == f64::NEG_INFINITY {
        "-inf".into()
    } else if x.is_nan() {
        "nan".into()
    } else {
        let s = format!("{x:?}");
        // Rust writes 1e-5 as "1e-5", which TOML accepts; integers come out as "1.0".
        s
    }
}

/// A number for a message: plain where that reads well, in exponent form when very large or
/// very small (1e-300, not three hundred zeros).
pub fn show(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-4..1e6).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}
