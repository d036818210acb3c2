//! The Presets section of the side panel: the loaded preset with its dirty
//! marker and description, Save / Save as / Save to user presets, undo/redo,
//! and the preset list (click to load; dropping a `.toml` on the window works too).
//!
//! The section edits its [`PresetState`] (the name field, the description
//! question, the list) and the preset's description in the parameters; saving,
//! loading, undo and the gallery are the [`Action`]s it returns. The banner
//! about a preset changed on disk is [`crate::app::presets::watch::banner`].

use egui::RichText;

use crate::app::action::{Action, Window};
use crate::app::presets::PresetState;
use crate::params::RenderParams;

/// What the section shows of the app beyond the presets: the dirty marker
/// ([`crate::app::WorkbenchApp::preset_dirty`]) and whether undo and redo have a step.
#[derive(Clone, Copy, Debug, Default)]
pub struct PresetShown {
    pub dirty: bool,
    pub can_undo: bool,
    pub can_redo: bool,
}

/// Height of the preset list before it scrolls, points.
const LIST_HEIGHT: f32 = 56.0;

/// The section; what to save, load or undo is returned, in the order asked.
pub fn section(presets: &mut PresetState, params: &mut RenderParams, shown: PresetShown, ui: &mut egui::Ui) -> Vec<Action> {
    let mut actions = Vec::new();
    let dirty = shown.dirty;
    // The marker shares the preset's line: a line of its own that came and
    // went would move everything below it under the pointer.
    ui.horizontal(|ui| {
        match &presets.loaded {
            Some(loaded) => {
                let name = loaded.path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
                ui.label(format!("Loaded: {name}")).on_hover_text(loaded.path.display().to_string());
            }
            None => {
                ui.label("Loaded: none (drop a .toml here or pick one below)");
            }
        }
        if dirty {
            ui.label(RichText::new("* modified").color(ui.visuals().warn_fg_color))
                .on_hover_text("The parameters differ from the loaded preset");
        }
    });
    if let Some(pending) = &presets.pending {
        ui.horizontal(|ui| {
            ui.spinner();
            ui.label(format!("Loading {} for {}", pending.volume, pending.path.display()));
        });
    }
    ui.horizontal(|ui| {
        let label = ui.label("Description");
        let mut text = params.description.clone().unwrap_or_default();
        let response = ui
            .add(egui::TextEdit::singleline(&mut text).hint_text("one line, saved with the preset").desired_width(f32::INFINITY))
            .labelled_by(label.id);
        if response.changed() {
            let line: String = text.chars().filter(|c| *c != '\n' && *c != '\r').collect();
            params.description = (!line.is_empty()).then_some(line);
        }
    });
    ui.horizontal(|ui| {
        let save_target = presets.loaded.as_ref().map(|l| l.path.clone());
        let save = ui.button("Save").on_hover_text(match &save_target {
            Some(p) => format!("Overwrite {}", p.display()),
            None => "Save to the user presets under the name below".to_owned(),
        });
        if save.clicked() {
            actions.push(save_target.map_or(Action::SaveToUserPresets, Action::SavePreset));
        }
        if ui.button("Save as...").on_hover_text("Choose a file (needs a desktop file dialog)").clicked() {
            actions.extend(save_as_dialog(presets));
        }
        if ui.add_enabled(shown.can_undo, egui::Button::new("Undo")).on_hover_text("Ctrl+Z").clicked() {
            actions.push(Action::Undo);
        }
        if ui.add_enabled(shown.can_redo, egui::Button::new("Redo")).on_hover_text("Ctrl+Shift+Z").clicked() {
            actions.push(Action::Redo);
        }
        if ui.button("Refresh list").on_hover_text("Read the preset folders again").clicked() {
            presets.rescan();
        }
        if ui.button("Gallery...").on_hover_text("Thumbnails of every preset on this volume; click one to apply it").clicked() {
            actions.push(Action::ShowWindow(Window::Gallery, true));
        }
    });
    ui.horizontal(|ui| {
        let label = ui.label("Name");
        ui.add(egui::TextEdit::singleline(&mut presets.save_name).desired_width(120.0)).labelled_by(label.id);
        if ui.button("Save to user presets").on_hover_text(user_dir_text(presets)).clicked() {
            // A new preset gets its own description, not the loaded one's.
            let loaded = presets.loaded.as_ref().and_then(|l| l.params.description.clone());
            if params.description.is_none() || params.description == loaded {
                presets.asking_description = Some(String::new());
            } else {
                actions.push(Action::SaveToUserPresets);
            }
        }
    });
    if let Some(mut text) = presets.asking_description.take() {
        let mut keep = true;
        // The field and its buttons on two rows, each within the panel's
        // width: one wider row would widen the panel and shrink the view.
        let mut enter = false;
        ui.horizontal(|ui| {
            let label = ui.label("Describe it");
            let field = ui
                .add(egui::TextEdit::singleline(&mut text).hint_text("what this preset is for").desired_width(f32::INFINITY))
                .labelled_by(label.id);
            enter = field.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
        });
        ui.horizontal(|ui| {
            if ui.button("Save with this description").clicked() || enter {
                let line: String = text.chars().filter(|c| *c != '\n' && *c != '\r').collect();
                params.description = (!line.trim().is_empty()).then_some(line);
                actions.push(Action::SaveToUserPresets);
                keep = false;
            }
            if ui.button("Cancel").clicked() {
                keep = false;
            }
        });
        if keep {
            presets.asking_description = Some(text);
        }
    }
    if let Some(error) = &presets.error {
        ui.colored_label(ui.visuals().error_fg_color, error.as_str());
    }
    if let Some(status) = &presets.status {
        ui.label(RichText::new(status).weak());
    }
    actions.extend(preset_list(presets, ui));
    actions
}

fn user_dir_text(presets: &PresetState) -> String {
    match &presets.user_dir {
        Some(d) => format!("Save into {}", d.display()),
        None => "No user preset folder (HOME is not set)".to_owned(),
    }
}

/// *Save as...*: the file chosen is the returned action (none chosen says so in the status).
fn save_as_dialog(presets: &mut PresetState) -> Option<Action> {
    let mut dialog = rfd::FileDialog::new().set_title("Save preset").add_filter("volwb preset", &["toml"]);
    if let Some(dir) = presets.loaded.as_ref().and_then(|l| l.path.parent().map(|p| p.to_path_buf())).or_else(|| presets.user_dir.clone()) {
        let _ = std::fs::create_dir_all(&dir);
        dialog = dialog.set_directory(dir);
    }
    if let Some(name) = crate::app::presets::file_name_for(&presets.save_name) {
        dialog = dialog.set_file_name(name);
    }
    match dialog.save_file() {
        Some(mut path) => {
            if path.extension().is_none() {
                path.set_extension("toml");
            }
            Some(Action::SavePreset(path))
        }
        None => {
            presets.status = Some("Not saved: no file chosen (without a desktop file dialog use Save to user presets)".to_owned());
            None
        }
    }
}

/// The project's and the user's presets; the one clicked is loaded.
fn preset_list(presets: &PresetState, ui: &mut egui::Ui) -> Option<Action> {
    let mut clicked = None;
    let loaded = presets.loaded.as_ref().map(|l| l.path.clone());
    // Drag the bottom edge to show more entries.
    egui::Resize::default()
        .id_salt("preset list size")
        .default_height(LIST_HEIGHT)
        .min_height(40.0)
        .max_height(800.0)
        .with_stroke(true)
        .show(ui, |ui| {
            egui::ScrollArea::vertical().id_salt("preset list").auto_shrink(false).show(ui, |ui| {
                for user in [false, true] {
                    let entries: Vec<_> = presets.entries.iter().filter(|e| e.user == user).collect();
                    let heading = if user { "User presets" } else { "Project presets" };
                    let dir = if user { &presets.user_dir } else { &presets.project_dir };
                    ui.label(RichText::new(heading).small().strong())
                        .on_hover_text(dir.as_ref().map_or("not found".to_owned(), |d| d.display().to_string()));
                    if entries.is_empty() {
                        ui.label(RichText::new("none yet").small().weak());
                    }
                    for entry in entries {
                        let selected = loaded.as_ref() == Some(&entry.path);
                        let response = ui.selectable_label(selected, &entry.name).on_hover_text(entry.path.display().to_string());
                        if response.clicked() {
                            clicked = Some(entry.path.clone());
                        }
                        // One line each; the whole text shows on hover.
                        let text = match (&entry.description, &entry.error) {
                            (_, Some(error)) => RichText::new(format!("invalid: {error}")).small().color(ui.visuals().error_fg_color),
                            (Some(d), None) => RichText::new(d).small().weak(),
                            (None, None) => RichText::new("(no description)").small().weak(),
                        };
                        ui.add(egui::Label::new(text).truncate());
                    }
                }
            });
        });
    clicked.map(Action::LoadPreset)
}
