//! A small JSON reader and writer for the controller protocol.
//!
//! Written here rather than taken from `serde_json` for two reasons: numbers are parsed with
//! Rust's correctly rounded `str::parse::<f64>` (serde_json's default float parser may be one
//! unit in the last place off, which would break the bit-identical comparison of a pipe
//! controller with an in-process one), and objects keep their keys in document order (the
//! order of a controller's trace channels). Writing uses `ryu`, the shortest decimal that reads
//! back to the same `f64`, which Python's `float()` and `json.loads` read exactly.
//!
//! The reader also accepts the non-JSON number tokens `NaN`, `Infinity`, `-Infinity` (what
//! Python's `json.dumps` writes for non-finite floats) and `nan`, `inf`, `-inf` (what its
//! `repr` writes), so that a controller that computes a non-finite torque gets the diagnostic
//! "non-finite torque" rather than "not JSON".

use std::fmt::Write as _;

/// A parsed JSON value. Objects keep their members in document order.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// `null`.
    Null,
    /// `true` or `false`.
    Bool(bool),
    /// A number with a fraction or an exponent, a negative one, or a non-finite token.
    Num(f64),
    /// A non-negative integer written with digits only that fits in a `u64` (`k`, `seed`).
    Int(u64),
    /// A string.
    Str(String),
    /// An array.
    Arr(Vec<Value>),
    /// An object, members in document order.
    Obj(Vec<(String, Value)>),
}

impl Value {
    /// The member `key` of an object (the first one if repeated).
    pub fn get(&self, key: &str) -> Option<&Value> {
        match self {
            Value::Obj(m) => m.iter().find(|(k, _)| k == key).map(|(_, v)| v),
            _ => None,
        }
    }

    /// The number, if this is one.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Value::Num(v) => Some(*v),
            Value::Int(i) => Some(*i as f64),
            _ => None,
        }
    }

    /// The string, if this is one.
    pub fn as_str(&self) -> Option<&str> {
        match self {
            Value::Str(s) => Some(s),
            _ => None,
        }
    }

    /// A short name of the value's type, for diagnostics.
    pub fn kind(&self) -> &'static str {
        match self {
            Value::Null => "null",
            Value::Bool(_) => "a boolean",
            Value::Num(_) | Value::Int(_) => "a number",
            Value::Str(_) => "a string",
            Value::Arr(_) => "an array",
            Value::Obj(_) => "an object",
        }
    }
}

/// Why a line is not JSON: what was expected and at which byte column (1-based).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("not JSON: {what} at column {col}")]
pub struct JsonError {
    /// What was expected or found.
    pub what: String,
    /// Byte column, 1-based.
    pub col: usize,
}

/// Deepest nesting accepted (a hostile line cannot overflow the stack).
const MAX_DEPTH: usize = 64;

/// Parses one JSON value that must fill the whole text (surrounding whitespace allowed).
pub fn parse(text: &str) -> Result<Value, JsonError> {
    let mut p = Parser {
        s: text.as_bytes(),
        i: 0,
    };
    p.ws();
    let v = p.value(0)?;
    p.ws();
    if p.i != p.s.len() {
        return Err(p.err("end of line after the value"));
    }
    Ok(v)
}

struct Parser<'a> {
    s: &'a [u8],
    i: usize,
}

impl Parser<'_> {
    fn err(&self, what: &str) -> JsonError {
        let found = match self.s.get(self.i) {
            Some(&b) if b.is_ascii_graphic() => format!("`{}`", b as char),
            Some(&b) => format!("byte 0x{b:02x}"),
            None => "end of line".to_string(),
        };
        JsonError {
            what: format!("expected {what}, found {found}"),
            col: self.i + 1,
        }
    }

    fn ws(&mut self) {
        while let Some(b' ' | b'\t' | b'\r' | b'\n') = self.s.get(self.i) {
            self.i += 1;
        }
    }

    fn eat(&mut self, lit: &str) -> bool {
        if self.s[self.i..].starts_with(lit.as_bytes()) {
            self.i += lit.len();
            true
        } else {
            false
        }
    }

    fn value(&mut self, depth: usize) -> Result<Value, JsonError> {
        if depth > MAX_DEPTH {
            return Err(self.err(&format!("at most {MAX_DEPTH} levels of nesting")));
        }
        match self.s.get(self.i) {
            Some(b'{') => self.object(depth),
            Some(b'[') => self.array(depth),
            Some(b'"') => Ok(Value::Str(self.string()?)),
            Some(b't') if self.eat("true") => Ok(Value::Bool(true)),
            Some(b'f') if self.eat("false") => Ok(Value::Bool(false)),
            Some(b'n') if self.eat("null") => Ok(Value::Null),
            Some(b'n') if self.eat("nan") => Ok(Value::Num(f64::NAN)),
            Some(b'N') if self.eat("NaN") => Ok(Value::Num(f64::NAN)),
            Some(b'I') if self.eat("Infinity") => Ok(Value::Num(f64::INFINITY)),
            Some(b'i') if self.eat("inf") => Ok(Value::Num(f64::INFINITY)),
            Some(b'-') if self.eat("-Infinity") => Ok(Value::Num(f64::NEG_INFINITY)),
            Some(b'-') if self.eat("-inf") => Ok(Value::Num(f64::NEG_INFINITY)),
            Some(b'-' | b'0'..=b'9') => self.number(),
            _ => Err(self.err("a value")),
        }
    }

    /// An object; a key given twice is refused (readers disagree on which value counts:
    /// Python's `json` keeps the last, others the first).
    fn object(&mut self, depth: usize) -> Result<Value, JsonError> {
        let mut keys: std::collections::HashSet<String> = std::collections::HashSet::new();
        let members = self.sequence(b'}', |p| {
            if p.s.get(p.i) != Some(&b'"') {
                return Err(p.err("a string key"));
            }
            let col = p.i + 1;
            let k = p.string()?;
            if keys.contains(&k) {
                return Err(JsonError {
                    what: format!(
                        "each key once, found `{}` a second time (readers disagree on which \
                         value counts)",
                        k.escape_debug()
                    ),
                    col,
                });
            }
            keys.insert(k.clone());
            p.ws();
            if !p.eat(":") {
                return Err(p.err("`:`"));
            }
            p.ws();
            Ok((k, p.value(depth + 1)?))
        })?;
        Ok(Value::Obj(members))
    }

    fn array(&mut self, depth: usize) -> Result<Value, JsonError> {
        Ok(Value::Arr(self.sequence(b']', |p| p.value(depth + 1))?))
    }

    /// The comma-separated items of an object or array, from its opening bracket through
    /// `close`.
    fn sequence<T>(
        &mut self,
        close: u8,
        mut item: impl FnMut(&mut Self) -> Result<T, JsonError>,
    ) -> Result<Vec<T>, JsonError> {
        self.i += 1;
        let mut items = Vec::new();
        self.ws();
        if self.s.get(self.i) == Some(&close) {
            self.i += 1;
            return Ok(items);
        }
        loop {
            self.ws();
            items.push(item(self)?);
            self.ws();
            if self.eat(",") {
                continue;
            }
            if self.s.get(self.i) == Some(&close) {
                self.i += 1;
                return Ok(items);
            }
            return Err(self.err(&format!("`,` or `{}`", close as char)));
        }
    }

    fn hex4(&mut self) -> Result<u32, JsonError> {
        let h = self
            .s
            .get(self.i..self.i + 4)
            .and_then(|h| std::str::from_utf8(h).ok())
            .and_then(|h| u32::from_str_radix(h, 16).ok())
            .ok_or_else(|| self.err("four hex digits"))?;
        self.i += 4;
        Ok(h)
    }

    fn string(&mut self) -> Result<String, JsonError> {
        self.i += 1; // opening quote
        let mut out = String::new();
        loop {
            let start = self.i;
            while let Some(&b) = self.s.get(self.i) {
                if b == b'"' || b == b'\\' || b < 0x20 {
                    break;
                }
                self.i += 1;
            }
            // The input is a &str, so a run without quote or backslash is valid UTF-8.
            out.push_str(std::str::from_utf8(&self.s[start..self.i]).unwrap_or("\u{fffd}"));
            match self.s.get(self.i) {
                Some(b'"') => {
                    self.i += 1;
                    return Ok(out);
                }
                Some(b'\\') => {
                    self.i += 1;
                    let c = match self.s.get(self.i) {
                        Some(b'"') => '"',
                        Some(b'\\') => '\\',
                        Some(b'/') => '/',
                        Some(b'b') => '\u{8}',
                        Some(b'f') => '\u{c}',
                        Some(b'n') => '\n',
                        Some(b'r') => '\r',
                        Some(b't') => '\t',
                        Some(b'u') => {
                            self.i += 1;
                            let hi = self.hex4()?;
                            let code = if (0xD800..0xDC00).contains(&hi) && self.eat("\\u") {
                                let lo = self.hex4()?;
                                0x10000 + ((hi - 0xD800) << 10) + (lo.wrapping_sub(0xDC00) & 0x3FF)
                            } else {
                                hi
                            };
                            out.push(char::from_u32(code).unwrap_or('\u{fffd}'));
                            continue;
                        }
                        _ => {
                            return Err(
                                self.err("an escape (\\\" \\\\ \\/ \\b \\f \\n \\r \\t \\u)")
                            );
                        }
                    };
                    out.push(c);
                    self.i += 1;
                }
                Some(_) => return Err(self.err("a control character escaped")),
                None => return Err(self.err("a closing `\"`")),
            }
        }
    }

    fn digits(&mut self) -> usize {
        let start = self.i;
        while let Some(b'0'..=b'9') = self.s.get(self.i) {
            self.i += 1;
        }
        self.i - start
    }

    fn number(&mut self) -> Result<Value, JsonError> {
        let start = self.i;
        if self.s.get(self.i) == Some(&b'-') {
            self.i += 1;
        }
        if self.digits() == 0 {
            return Err(self.err("a digit"));
        }
        if self.s.get(self.i) == Some(&b'.') {
            self.i += 1;
            if self.digits() == 0 {
                return Err(self.err("a digit after `.`"));
            }
        }
        if let Some(b'e' | b'E') = self.s.get(self.i) {
            self.i += 1;
            if let Some(b'+' | b'-') = self.s.get(self.i) {
                self.i += 1;
            }
            if self.digits() == 0 {
                return Err(self.err("a digit in the exponent"));
            }
        }
        let text = std::str::from_utf8(&self.s[start..self.i]).unwrap_or("");
        if text.bytes().all(|b| b.is_ascii_digit())
            && let Ok(i) = text.parse::<u64>()
        {
            return Ok(Value::Int(i));
        }
        match text.parse::<f64>() {
            Ok(v) => Ok(Value::Num(v)),
            Err(_) => Err(JsonError {
                what: format!("a number, found `{text}`"),
                col: start + 1,
            }),
        }
    }
}

/// Appends the shortest round-trip decimal of `v` (`null` if not finite).
pub fn push_f64(out: &mut String, v: f64) {
    if v.is_finite() {
        let mut b = ryu::Buffer::new();
        out.push_str(b.format_finite(v));
    } else {
        out.push_str("null");
    }
}

/// Appends `"key":value` for each member, separated by commas (values as [`push_f64`]).
pub fn push_members(out: &mut String, members: &[(&str, f64)]) {
    for (i, (k, v)) in members.iter().enumerate() {
        if i > 0 {
            out.push(',');
        }
        push_str(out, k);
        out.push(':');
        push_f64(out, *v);
    }
}

/// Appends `v` or `null`.
pub fn push_opt_f64(out: &mut String, v: Option<f64>) {
    match v {
        Some(v) => push_f64(out, v),
        None => out.push_str("null"),
    }
}

/// Appends `[a,b]`.
pub fn push_pair(out: &mut String, v: [f64; 2]) {
    out.push('[');
    push_f64(out, v[0]);
    out.push(',');
    push_f64(out, v[1]);
    out.push(']');
}

/// Appends a JSON string literal with the escapes JSON requires.
pub fn push_str(out: &mut String, s: &str) {
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            c if (c as u32) < 0x20 => {
                let _ = write!(out, "\\u{:04x}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_key_given_twice_is_refused_at_its_column() {
        let e = parse(r#"{"tau_l_nm": 1, "tau_r_nm": 2, "tau_l_nm": 3}"#).expect_err("twice");
        assert_eq!(e.col, 32, "{e}");
        assert!(e.what.contains("`tau_l_nm` a second time"), "{e}");
        // Among many keys (a wide trace), a repeat at the end is still found.
        let mut wide: String = (0..5000).map(|i| format!("\"k{i}\": {i}, ")).collect();
        wide.insert(0, '{');
        let at = wide.len() + 1;
        wide.push_str("\"k17\": 0}");
        let e = parse(&wide).expect_err("repeat");
        assert_eq!(e.col, at, "{e}");
        // The same key in two different objects is fine.
        assert!(parse(r#"{"a": {"k": 1}, "b": {"k": 2}}"#).is_ok());
    }

    #[test]
    fn parses_nested_values_in_order() {
        let v =
            parse(r#" {"b": [1, -2.5e-3, true, null], "a": {"x": "h\u00e9\n"}} "#).expect("valid");
        let Value::Obj(m) = &v else {
            panic!("object expected")
        };
        assert_eq!(m[0].0, "b");
        assert_eq!(m[1].0, "a");
        assert_eq!(
            v.get("a").and_then(|a| a.get("x")).and_then(Value::as_str),
            Some("hé\n")
        );
        let Some(Value::Arr(b)) = v.get("b") else {
            panic!("array expected")
        };
        assert_eq!(b[1].as_f64(), Some(-2.5e-3));
        assert_eq!(b[0], Value::Int(1));
        assert_eq!(parse("18446744073709551615"), Ok(Value::Int(u64::MAX)));
        assert_eq!(
            parse("18446744073709551616"),
            Ok(Value::Num(1.8446744073709552e19))
        );
        assert_eq!(parse("12.0"), Ok(Value::Num(12.0)));
    }

    #[test]
    fn rejects_garbage_with_a_column() {
        for (text, col) in [
            ("{\"a\":}", 6),
            ("{\"a\":1,}", 8),
            ("hello", 1),
            ("{\"a\":1} x", 9),
            ("{\"a\":01.}", 9),
            ("", 1),
        ] {
            let e = parse(text).expect_err(text);
            assert_eq!(e.col, col, "{text}: {e}");
        }
        let deep = "[".repeat(100) + &"]".repeat(100);
        assert!(parse(&deep).is_err());
    }

    #[test]
    fn non_finite_tokens_read_as_numbers() {
        for t in ["NaN", "nan", "Infinity", "-Infinity", "inf", "-inf"] {
            let v = parse(t).expect(t).as_f64().expect("number");
            assert!(!v.is_finite(), "{t}");
        }
    }

    #[test]
    fn floats_round_trip_exactly() {
        let vals = [
            0.1,
            -0.0,
            1.0 / 3.0,
            1e-300,
            f64::MAX,
            f64::MIN_POSITIVE,
            5e-324,
            2.0f64.sqrt(),
        ];
        for v in vals {
            let mut s = String::new();
            push_f64(&mut s, v);
            let back = parse(&s).expect(&s).as_f64().expect("number");
            assert_eq!(back.to_bits(), v.to_bits(), "{s}");
        }
        let mut s = String::new();
        push_str(&mut s, "a\"b\\c\u{1}");
        assert_eq!(s, r#""a\"b\\c\u0001""#);
        assert_eq!(parse(&s).expect("valid").as_str(), Some("a\"b\\c\u{1}"));
    }
}
