//! Server-provided free text (an e-stop's `by`, a fault, a lease holder, an error
//! message) made safe to print on a terminal: every control character and bidi override
//! is shown escaped, so a string can never move the cursor, clear the screen or recolour
//! what follows. Every place ckcmctl prints such text for people goes through
//! [`shown`]; JSON output escapes control characters by itself.

/// `text` with its control characters escaped: `\n`, `\r`, `\t`, `\xNN` for the other
/// C0 and C1 controls and DEL, `\u{NNNN}` for the bidi controls (U+061C, U+200E, U+200F,
/// U+202A-U+202E, U+2066-U+2069). Everything else, backslashes included, as it is.
pub fn shown(text: &str) -> String {
    if !text.chars().any(needs_escape) {
        return text.to_owned();
    }
    let mut out = String::with_capacity(text.len() + 8);
    for c in text.chars() {
        match c {
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            c if c.is_control() => out.push_str(&format!("\\x{:02x}", u32::from(c))),
            c if is_bidi_control(c) => out.push_str(&format!("\\u{{{:04x}}}", u32::from(c))),
            c => out.push(c),
        }
    }
    out
}

fn needs_escape(c: char) -> bool {
    c.is_control() || is_bidi_control(c)
}

fn is_bidi_control(c: char) -> bool {
    matches!(c, '\u{061c}' | '\u{200e}' | '\u{200f}' | '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}')
}

#[cfg(test)]
mod tests {
    use super::shown;

    #[test]
    fn control_characters_are_escaped_and_the_rest_kept() {
        assert_eq!(shown("operator Anna"), "operator Anna");
        assert_eq!(shown("µ-Ω ✓ C:\\rig"), "µ-Ω ✓ C:\\rig");
        assert_eq!(
            shown("\u{1b}[2J\u{1b}]0;pwned\u{7}"),
            "\\x1b[2J\\x1b]0;pwned\\x07"
        );
        assert_eq!(shown("a\nb\rc\td\u{7f}"), "a\\nb\\rc\\td\\x7f");
        assert_eq!(shown("\u{9b}31m"), "\\x9b31m", "C1 CSI");
        assert_eq!(shown("abc\u{202e}fed"), "abc\\u{202e}fed");
        for escaped in [shown("\u{1b}\u{0}\u{9b}\u{202e}\u{2066}"), shown("\n\r")] {
            assert!(!escaped.chars().any(super::needs_escape), "{escaped:?}");
        }
    }
}
