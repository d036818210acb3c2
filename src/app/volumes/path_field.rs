//! Opening a volume by typing its path: for desktops without a file dialog
//! (no xdg portal, as under Xvfb). Completes directories as you type and
//! offers the recent volumes and built-ins when empty.

use std::path::Path;

use crate::app::BUILTIN_VOLUMES;
use crate::app::action::Action;

/// How many completions are listed.
const MAX_COMPLETIONS: usize = 8;

#[derive(Default)]
pub struct PathField {
    pub text: String,
    /// Why the file dialog gave nothing, shown above the field.
    pub dialog_note: Option<String>,
}

/// The entries of `input`'s folder whose names start with its last part,
/// folders first (with a trailing `/`), then files that may be a volume or
/// a preset ([`may_open`]), each sorted; hidden entries only when the part
/// starts with a dot.
pub fn complete_path(input: &str) -> Vec<String> {
    let (dir, prefix) = match input.rfind('/') {
        Some(i) => (&input[..=i], &input[i + 1..]),
        None => ("", input),
    };
    let read_dir = if dir.is_empty() { Path::new(".") } else { Path::new(dir) };
    let Ok(entries) = std::fs::read_dir(read_dir) else { return Vec::new() };
    let mut folders = Vec::new();
    let mut files = Vec::new();
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if !name.starts_with(prefix) || (name.starts_with('.') && !prefix.starts_with('.')) {
            continue;
        }
        if entry.path().is_dir() {
            folders.push(format!("{dir}{name}/"));
        } else if may_open(&name) {
            files.push(format!("{dir}{name}"));
        }
    }
    folders.sort();
    files.sort();
    folders.extend(files);
    folders
}

/// Whether a file named `name` may be something volwb opens. Volumes come
/// under many names (DICOM slices have none, or a UID for one), so only what
/// is surely not one is left out: licences and read-mes, text, code, images
/// and documents.
pub fn may_open(name: &str) -> bool {
    let lower = name.to_ascii_lowercase();
    const NOT_VOLUMES: [&str; 18] =
        ["md", "txt", "rst", "py", "sh", "rs", "png", "jpg", "jpeg", "gif", "svg", "json", "html", "pdf", "csv", "log", "yml", "yaml"];
    let documents = ["license", "licence", "copying", "readme", "notice", "authors", "changelog"];
    if documents.iter().any(|d| lower.starts_with(d)) {
        return false;
    }
    !lower.rsplit_once('.').is_some_and(|(_, ext)| NOT_VOLUMES.contains(&ext))
}

/// The longest prefix all of `candidates` share (what Tab completes to).
pub fn common_prefix(candidates: &[String]) -> Option<String> {
    let first = candidates.first()?;
    let mut len = first.len();
    for c in &candidates[1..] {
        len = len.min(first.bytes().zip(c.bytes()).take_while(|(a, b)| a == b).count());
    }
    while !first.is_char_boundary(len) {
        len -= 1;
    }
    Some(first[..len].to_owned())
}

/// "name/" of a folder path "a/b/name/", "name" of a file path "a/b/name".
fn last_part(path: &str) -> String {
    let trimmed = path.trim_end_matches('/');
    let name = trimmed.rsplit('/').next().unwrap_or(trimmed);
    if path.ends_with('/') { format!("{name}/") } else { name.to_owned() }
}

/// Why no desktop file dialog can be shown here, when that can be told.
pub fn no_dialog_reason() -> Option<&'static str> {
    if std::env::var_os("DBUS_SESSION_BUS_ADDRESS").is_none_or(|v| v.is_empty()) {
        Some("No desktop file dialog: there is no D-Bus session, so no xdg portal to ask: type a path below.")
    } else {
        None
    }
}

/// The path field with its completions (and the note of an Open that found
/// no dialog); the volume to open once one is given.
pub fn ui(field: &mut PathField, ui: &mut egui::Ui) -> Option<Action> {
    if let Some(note) = &field.dialog_note {
        ui.colored_label(ui.visuals().warn_fg_color, note.as_str());
    }
    let mut open = None;
    ui.horizontal(|ui| {
        let label = ui.label("Path");
        let edit = egui::TextEdit::singleline(&mut field.text)
            .hint_text("a volume file, a preset .toml or builtin:house64")
            .desired_width(ui.available_width() - 50.0);
        let response = ui.add(edit).labelled_by(label.id);
        let enter = response.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
        if response.has_focus() && ui.input_mut(|i| i.consume_key(egui::Modifiers::NONE, egui::Key::Tab)) {
            if let Some(prefix) = common_prefix(&complete_path(&field.text)) {
                field.text = prefix;
            }
            response.request_focus();
        }
        let go = ui.add_enabled(!field.text.trim().is_empty(), egui::Button::new("Go")).on_hover_text("Open this path (or press Enter)");
        if (enter || go.clicked()) && !field.text.trim().is_empty() {
            open = Some(field.text.trim().to_owned());
        }
    });
    let text = field.text.clone();
    // Empty: the Recent and Built-in lists above offer those.
    let suggestions: Vec<String> = if text.is_empty() {
        Vec::new()
    } else if text.starts_with("builtin:") {
        BUILTIN_VOLUMES.iter().filter(|b| b.starts_with(&text) && **b != text).map(|s| s.to_string()).collect()
    } else {
        // Not the typed folder itself (`dicom-ct5n/` under `dicom-ct5n`, once it is open).
        let folder = format!("{}/", text.trim_end_matches('/'));
        complete_path(&text).into_iter().filter(|c| *c != text && *c != folder).take(MAX_COMPLETIONS).collect()
    };
    if !suggestions.is_empty() {
        ui.indent("path completions", |ui| {
            for s in suggestions {
                let shown = if s.starts_with("builtin:") { s.clone() } else { last_part(&s) };
                if ui.selectable_label(false, egui::RichText::new(shown)).on_hover_text(&s).clicked() {
                    if s.ends_with('/') {
                        field.text = s;
                    } else {
                        field.text = s.clone();
                        open = Some(s);
                    }
                }
            }
        });
    }
    let spec = open?;
    field.dialog_note = None;
    Some(Action::OpenVolume(spec))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn completes_folders_first_then_files_and_their_common_prefix() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir(dir.path().join("alpine")).unwrap();
        std::fs::write(dir.path().join("alpha.raw"), b"").unwrap();
        std::fs::write(dir.path().join("beta.raw"), b"").unwrap();
        std::fs::write(dir.path().join(".hidden"), b"").unwrap();
        let base = format!("{}/", dir.path().display());
        let got = complete_path(&format!("{base}al"));
        assert_eq!(got, [format!("{base}alpine/"), format!("{base}alpha.raw")]);
        assert_eq!(common_prefix(&got), Some(format!("{base}alp")));
        assert_eq!(complete_path(&base).len(), 3, "hidden entries stay hidden");
        assert!(complete_path("/no/such/folder/x").is_empty());
        // Licences, read-mes and scripts are not offered; a DICOM slice with no extension is.
        for name in ["LICENSE-nibabel", "README.md", "make_series.py", "IM000001", "ct.nii.gz", "1.2.840.1.5"] {
            std::fs::write(dir.path().join(name), b"").unwrap();
        }
        let offered = complete_path(&base);
        let names: Vec<&str> = offered.iter().map(|p| p.trim_start_matches(&base)).collect();
        assert_eq!(names, ["alpine/", "1.2.840.1.5", "IM000001", "alpha.raw", "beta.raw", "ct.nii.gz"]);
    }
}
