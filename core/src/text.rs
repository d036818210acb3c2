//! Text as one-line messages show it (SPEC §5: an error is one line).

/// `s` with its control characters escaped (`\n` for a newline), so that a
/// key, a value or a path quoted in a message keeps the message on one line.
pub fn one_line(s: &str) -> String {
    s.chars().flat_map(|c| if c.is_control() { c.escape_default().collect() } else { vec![c] }).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn control_characters_are_escaped_and_the_rest_kept() {
        assert_eq!(one_line("a\nb\tc\u{7}d é"), "a\\nb\\tc\\u{7}d é");
    }
}
