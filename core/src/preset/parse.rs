//! Preset text to a TOML table, with the line and column of a syntax error.

use super::*;

/// Parses preset text. `path` is only used in error messages.
pub fn from_toml_str(text: &str, path: Option<&Path>) -> Result<RenderParams, PresetError> {
    let table: Table = text.parse().map_err(|e: toml::de::Error| {
        let (line, column) = match e.span() {
            Some(span) => {
                let (l, c) = line_column(text, span.start);
                (Some(l), Some(c))
            }
            None => (None, None),
        };
        let message = e.message().trim().lines().map(str::trim).collect::<Vec<_>>().join("; ");
        PresetError::Parse { path: path.map(Path::to_path_buf), line, column, message: one_line(&message) }
    })?;
    from_table(&table, path)
}

/// Reads and parses a preset file.
pub fn load(path: &Path) -> Result<RenderParams, PresetError> {
    let text = std::fs::read_to_string(path).map_err(|source| PresetError::Io { path: path.to_path_buf(), action: "read", source })?;
    from_toml_str(&text, Some(path))
}

/// 1-based line and column (in characters) of a byte offset.
pub(super) fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let column = before[line_start..].chars().count() + 1;
    (line, column)
}
