//! The side panel's transfer-function section (scalar volumes).

use super::WorkbenchApp;

/// The TF section of a scalar volume.
pub fn section(app: &mut WorkbenchApp, ui: &mut egui::Ui) {
    let Some(range) = app.cpu_volume.as_ref().and_then(|v| v.volume.data_range()) else { return };
    let [lo, hi] = app.params.transfer.effective_range(range);
    ui.label(format!("range {lo} to {hi} (data {} to {})", range[0], range[1]));
}
