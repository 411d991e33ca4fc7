//! Literals Rhai reads back exactly: floats as the shortest text that parses to the same f32
//! (caldera builds Rhai with `f32_float`, so a literal is parsed straight to f32, no double
//! rounding), strings with the escapes Rhai's tokenizer accepts. NaN and infinities have no
//! literal and are refused by the caller before anything is written.

/// The shortest decimal text of a finite `v` that reads back to the same bits, always with a `.`
/// or an exponent so that Rhai reads a float (and `-0.0` keeps its sign).
pub fn float(v: f32) -> Option<String> {
    if !v.is_finite() {
        return None;
    }
    // Rust's `{:?}` for floats is the shortest round-trip form ("0.1", "1e-7", "3.4028235e38").
    let s = format!("{v:?}");
    Some(match s.find('e') {
        Some(i) if !s[..i].contains('.') => format!("{}.0{}", &s[..i], &s[i..]),
        _ => s,
    })
}

/// A double-quoted Rhai string: `\` and `"` escaped, control characters as `\u` escapes, every
/// other character (any language, emoji) as itself.
pub fn string(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\t' => out.push_str("\\t"),
            '\r' => out.push_str("\\r"),
            c if (c as u32) < 0x20 || c == '\u{7f}' => out.push_str(&format!("\\u{:04X}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floats_always_look_like_floats() {
        assert_eq!(float(1.0).as_deref(), Some("1.0"));
        assert_eq!(float(-0.0).as_deref(), Some("-0.0"));
        assert_eq!(float(1e-7).as_deref(), Some("1.0e-7"));
        assert_eq!(float(f32::MAX).as_deref(), Some("3.4028235e38"));
        assert_eq!(float(f32::NAN), None);
        assert_eq!(float(f32::INFINITY), None);
    }
}
