#![doc = include_str!("../README.md")]
#![forbid(unsafe_code)]
#![cfg_attr(
    not(test),
    deny(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::todo,
        clippy::unimplemented,
        clippy::dbg_macro,
        clippy::indexing_slicing
    )
)]

/// A 1-based line and column (in characters) in a text.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Position {
    /// 1-based line.
    pub line: usize,
    /// 1-based column, counted in characters.
    pub column: usize,
}

impl Position {
    /// The position of byte `offset` of `text` (clamped to the text).
    #[must_use]
    pub fn of_offset(text: &str, offset: usize) -> Self {
        let mut offset = offset.min(text.len());
        while !text.is_char_boundary(offset) {
            offset -= 1;
        }
        let before = text.get(..offset).unwrap_or("");
        let line_start = before.rfind('\n').map_or(0, |k| k + 1);
        Self {
            line: before.matches('\n').count() + 1,
            column: before.get(line_start..).unwrap_or("").chars().count() + 1,
        }
    }
}

/// How a loader treats a value that is valid (finite, of the right sign) but outside the
/// plausible range of the physical parameter it stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Plausibility {
    /// An implausible value is an error naming the field, its position and the range (default).
    #[default]
    Enforce,
    /// An implausible value is returned to the caller as a warning and the load goes on.
    Warn,
}

/// Options of the lifedrive loaders.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LoadOptions {
    /// What an implausible value is (default: an error).
    pub plausibility: Plausibility,
}

impl LoadOptions {
    /// Implausible values are warnings, not errors (the CLI's `--allow-implausible`).
    #[must_use]
    pub fn allowing_implausible() -> Self {
        Self {
            plausibility: Plausibility::Warn,
        }
    }
}

/// The plausible range `[min, max]` of a physical parameter, and why it is that.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlausibleRange {
    /// Smallest plausible value.
    pub min: f64,
    /// Largest plausible value.
    pub max: f64,
    /// The unit, for messages (`kg/m^3`, or empty).
    pub unit: &'static str,
}

impl PlausibleRange {
    /// Whether `value` lies in the range.
    #[must_use]
    pub fn contains(&self, value: f64) -> bool {
        value >= self.min && value <= self.max
    }
}

impl std::fmt::Display for PlausibleRange {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "[{}, {}]", Number(self.min), Number(self.max))?;
        if !self.unit.is_empty() {
            write!(f, " {}", self.unit)?;
        }
        Ok(())
    }
}

/// A number for messages: plain where that is short (`1.9`, `2100`), in scientific notation
/// for the very large and very small (`1e308`, `1e-50`) that a plain `{}` spells out digit by
/// digit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Number(pub f64);

impl std::fmt::Display for Number {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let v = self.0;
        if v == 0.0 || !v.is_finite() || (1e-4..1e9).contains(&v.abs()) {
            write!(f, "{v}")
        } else {
            write!(f, "{v:e}")
        }
    }
}

/// One step of a field path: a field name or a sequence index.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Segment<'a> {
    Field(&'a str),
    Index(usize),
}

/// Splits `a.b[2].c` into its segments; anything after the first space (a note such as
/// ` (x = 0, y = 1)`) is ignored. `None` for a path that is not of this form.
fn segments(path: &str) -> Option<Vec<Segment<'_>>> {
    let path = path.split(' ').next().unwrap_or("");
    let mut out = Vec::new();
    for part in path.split('.') {
        let (name, mut rest) = part.split_at(part.find('[').unwrap_or(part.len()));
        if name.is_empty() && out.is_empty() && rest.is_empty() {
            return None;
        }
        if !name.is_empty() {
            out.push(Segment::Field(name));
        }
        while let Some(inner) = rest.strip_prefix('[') {
            let close = inner.find(']')?;
            out.push(Segment::Index(inner.get(..close)?.parse().ok()?));
            rest = inner.get(close + 1..)?;
        }
        if !rest.is_empty() {
            return None;
        }
    }
    Some(out)
}

/// The line and column of the value at `path` in RON `text`: a dotted field path with sequence
/// indices (`gears[0].loss_torque_nm.z[657]`), as the validation errors of the lifedrive
/// crates name fields. Struct names, `Some(..)` and newtype variants (`Table((x: ..))`) on the
/// way are looked through. `None` if the path is not found (then the caller reports the error
/// without a position).
#[must_use]
pub fn locate(text: &str, path: &str) -> Option<Position> {
    locate_offset(text, path).map(|offset| Position::of_offset(text, offset))
}

/// The byte offset of the value at `path`, as [`locate`].
#[must_use]
pub fn locate_offset(text: &str, path: &str) -> Option<usize> {
    let scanner = Scanner { b: text.as_bytes() };
    let mut pos = scanner.skip_attributes(0);
    for segment in segments(path)? {
        pos = match segment {
            Segment::Field(name) => scanner.field(pos, name.as_bytes(), 0)?,
            Segment::Index(i) => scanner.index(pos, i, 0)?,
        };
    }
    Some(pos)
}

/// Deepest nesting of wrappers looked through, so hostile input cannot exhaust the stack.
const MAX_WRAPPERS: usize = 16;

/// A forgiving scanner of RON text: it never fails on malformed input, it only stops finding.
struct Scanner<'a> {
    b: &'a [u8],
}

fn is_ident_start(c: u8) -> bool {
    c.is_ascii_alphabetic() || c == b'_'
}

fn is_ident_char(c: u8) -> bool {
    c.is_ascii_alphanumeric() || c == b'_'
}

impl Scanner<'_> {
    fn at(&self, pos: usize) -> Option<u8> {
        self.b.get(pos).copied()
    }

    /// Skips whitespace and (nested block, line) comments.
    fn skip_ws(&self, mut pos: usize) -> usize {
        loop {
            match (self.at(pos), self.at(pos + 1)) {
                (Some(c), _) if c.is_ascii_whitespace() => pos += 1,
                (Some(b'/'), Some(b'/')) => {
                    while let Some(c) = self.at(pos) {
                        if c == b'\n' {
                            break;
                        }
                        pos += 1;
                    }
                }
                (Some(b'/'), Some(b'*')) => {
                    let mut depth = 0usize;
                    loop {
                        match (self.at(pos), self.at(pos + 1)) {
                            (None, _) => return pos,
                            (Some(b'/'), Some(b'*')) => {
                                depth += 1;
                                pos += 2;
                            }
                            (Some(b'*'), Some(b'/')) => {
                                depth -= 1;
                                pos += 2;
                                if depth == 0 {
                                    break;
                                }
                            }
                            _ => pos += 1,
                        }
                    }
                }
                _ => return pos,
            }
        }
    }

    /// Skips `#![enable(...)]` attributes at the top of a file.
    fn skip_attributes(&self, mut pos: usize) -> usize {
        loop {
            pos = self.skip_ws(pos);
            if self.at(pos) != Some(b'#') {
                return pos;
            }
            while let Some(c) = self.at(pos) {
                pos += 1;
                if c == b']' {
                    break;
                }
            }
        }
    }

    /// The end of an identifier starting at `pos`, if one does.
    fn ident_end(&self, pos: usize) -> Option<usize> {
        let mut end = pos;
        if self.at(end).is_some_and(is_ident_start) {
            while self.at(end).is_some_and(is_ident_char) {
                end += 1;
            }
            Some(end)
        } else {
            None
        }
    }

    /// The end of a string or character literal starting at `pos` (`"..."`, `'.'`,
    /// `r#"..."#`, `b"..."`), if one does.
    fn literal_end(&self, pos: usize) -> Option<usize> {
        let mut p = pos;
        if self.at(p) == Some(b'b') && matches!(self.at(p + 1), Some(b'"' | b'\'' | b'r')) {
            p += 1;
        }
        if self.at(p) == Some(b'r') && matches!(self.at(p + 1), Some(b'"' | b'#')) {
            let mut hashes = 0;
            p += 1;
            while self.at(p) == Some(b'#') {
                hashes += 1;
                p += 1;
            }
            if self.at(p) != Some(b'"') {
                return None;
            }
            p += 1;
            loop {
                match self.at(p)? {
                    b'"' if (1..=hashes).all(|k| self.at(p + k) == Some(b'#')) => {
                        return Some(p + 1 + hashes);
                    }
                    _ => p += 1,
                }
            }
        }
        let quote = match self.at(p) {
            Some(q @ (b'"' | b'\'')) => q,
            _ => return None,
        };
        p += 1;
        loop {
            match self.at(p) {
                None => return Some(p),
                Some(b'\\') => p += 2,
                Some(c) if c == quote => return Some(p + 1),
                Some(_) => p += 1,
            }
        }
    }

    /// The end of the value starting at `pos`: the first `,` or closing bracket outside
    /// brackets, strings and comments (or the end of the text).
    fn value_end(&self, mut pos: usize) -> usize {
        let mut depth = 0usize;
        loop {
            pos = self.skip_ws(pos);
            let Some(c) = self.at(pos) else {
                return pos;
            };
            if let Some(end) = self.literal_end(pos) {
                pos = end;
                continue;
            }
            if let Some(end) = self.ident_end(pos) {
                pos = end;
                continue;
            }
            match c {
                b'(' | b'[' | b'{' => depth += 1,
                b')' | b']' | b'}' | b',' if depth == 0 => return pos,
                b')' | b']' | b'}' => depth -= 1,
                _ => {}
            }
            pos += 1;
        }
    }

    /// If an entry `name: value` starts at `pos`, the name and the start of the value.
    fn struct_entry(&self, pos: usize) -> Option<(&[u8], usize)> {
        let end = self.ident_end(pos)?;
        let colon = self.skip_ws(end);
        if self.at(colon) == Some(b':') && self.at(colon + 1) != Some(b':') {
            Some((self.b.get(pos..end)?, self.skip_ws(colon + 1)))
        } else {
            None
        }
    }

    /// The start of the entries of the bracket (`open`) that opens the value at `pos`, after an
    /// optional name (`Vehicle(`, `Some(`, `Table(`).
    fn open(&self, pos: usize, open: u8) -> Option<usize> {
        let mut p = self.skip_ws(pos);
        if let Some(end) = self.ident_end(p) {
            p = self.skip_ws(end);
        }
        (self.at(p) == Some(open)).then(|| p + 1)
    }

    /// The value of field `name` of the struct at `pos`, looking through wrappers.
    fn field(&self, pos: usize, name: &[u8], wrappers: usize) -> Option<usize> {
        let mut p = self.open(pos, b'(')?;
        let mut first = true;
        loop {
            p = self.skip_ws(p);
            let value = match self.struct_entry(p) {
                Some((key, value)) if key == name => return Some(value),
                Some((_, value)) => value,
                None => {
                    // A tuple or newtype (`Some((..))`, `Table((..))`): look inside its first
                    // element.
                    if first
                        && wrappers < MAX_WRAPPERS
                        && let Some(found) = self.field(p, name, wrappers + 1)
                    {
                        return Some(found);
                    }
                    p
                }
            };
            first = false;
            p = self.skip_ws(self.value_end(value));
            if self.at(p) != Some(b',') {
                return None;
            }
            p += 1;
        }
    }

    /// Element `index` of the sequence at `pos`, looking through wrappers (`Some([..])`).
    fn index(&self, pos: usize, index: usize, wrappers: usize) -> Option<usize> {
        let Some(mut p) = self.open(pos, b'[') else {
            let inner = self.skip_ws(self.open(pos, b'(')?);
            return (wrappers < MAX_WRAPPERS)
                .then(|| self.index(inner, index, wrappers + 1))
                .flatten();
        };
        for _ in 0..index {
            p = self.skip_ws(self.value_end(self.skip_ws(p)));
            if self.at(p) != Some(b',') {
                return None;
            }
            p += 1;
        }
        p = self.skip_ws(p);
        (!matches!(self.at(p), None | Some(b']'))).then_some(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The text from the located value on, up to `len` bytes.
    fn at<'a>(text: &'a str, path: &str, len: usize) -> Option<&'a str> {
        let k = locate_offset(text, path)?;
        text.get(k..(k + len).min(text.len()))
    }

    #[test]
    fn finds_fields_indices_and_wrappers() {
        let text = "#![enable(implicit_some)]\n// c\nVehicle( /* a ( */ name: \"a)b,\", \
                    r: Polynomial(c0: 1.0),\n t: Table((x: [1, 2], y: [3, /* x */ NaN])),\n \
                    s: Some((v: -1)), q: [[1, 2], [3, 4]], e: 'x', )";
        assert_eq!(at(text, "name", 4), Some("\"a)b"));
        assert_eq!(at(text, "r.c0", 3), Some("1.0"));
        assert_eq!(at(text, "t.y[1]", 3), Some("NaN"));
        assert_eq!(at(text, "s.v", 2), Some("-1"));
        assert_eq!(at(text, "q[1][0]", 1), Some("3"));
        assert_eq!(at(text, "e", 3), Some("'x'"));
        assert_eq!(at(text, "t.y[2]", 1), None);
        assert_eq!(at(text, "missing", 1), None);
        assert_eq!(at(text, "r.c0 (note)", 3), Some("1.0"));
        let nan = locate(text, "t.y[1]").unwrap();
        assert_eq!(nan.line, 4);
        assert_eq!(&text.lines().nth(3).unwrap()[nan.column - 1..][..3], "NaN");
    }

    #[test]
    fn agrees_with_ron_on_what_it_finds() {
        #[derive(serde::Deserialize)]
        struct Inner {
            v: Vec<f64>,
        }
        #[derive(serde::Deserialize)]
        struct Outer {
            a: f64,
            inner: Vec<Inner>,
        }
        let text = "(a: 1.5, inner: [(v: [1.0]), (v: [2.0, 3.0, 4.0])])";
        let parsed: Outer = ron::from_str(text).unwrap();
        let offset = locate_offset(text, "inner[1].v[2]").unwrap();
        let tail = &text[offset..];
        assert!(tail.starts_with("4.0"), "{tail}");
        assert_eq!(parsed.inner[1].v[2], 4.0);
        assert_eq!(parsed.a, 1.5);
    }

    #[test]
    fn never_panics_on_garbage() {
        for text in [
            "", "(", "[", "(a:", "(a: [1,", "\"", "r#\"", "/*", "(a: 'x", "#![",
        ] {
            for path in ["a", "a[0]", "a.b", "[0]", "", ".", "a[", "a[x]"] {
                let _ = locate(text, path);
            }
        }
        let deep = "(".repeat(10_000);
        assert_eq!(locate(&deep, "a"), None);
    }

    #[test]
    fn range_display() {
        let r = PlausibleRange {
            min: 0.5,
            max: 2.0,
            unit: "kg/m^3",
        };
        assert_eq!(r.to_string(), "[0.5, 2] kg/m^3");
        assert!(r.contains(1.2) && !r.contains(f64::NAN));
        assert_eq!(Number(1e-50).to_string(), "1e-50");
        assert_eq!(Number(1e308).to_string(), "1e308");
        assert_eq!(Number(-2100.5).to_string(), "-2100.5");
    }
}
