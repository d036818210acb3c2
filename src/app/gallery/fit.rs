//! Which presets the gallery offers for a volume, in which order: a scalar
//! volume gets the presets with their own transfer function first (they are
//! written for scalar data), then the stage presets; an RGBA volume only the
//! stage presets, since SPEC §6 ignores a transfer function there.

use crate::params::RenderParams;

use crate::app::presets::PresetEntry;

/// A group of the gallery, shown under its own heading.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PresetGroup {
    /// Presets with their own `[transfer]`: CT and MR windows, MIP colours.
    Transfer,
    /// Presets of a stage and its settings, for any volume.
    Stage,
}

impl PresetGroup {
    pub fn heading(self) -> &'static str {
        match self {
            Self::Transfer => "Transfer-function presets",
            Self::Stage => "Stage presets",
        }
    }

    pub fn of(entry: &PresetEntry) -> Self {
        if entry.sets_transfer { Self::Transfer } else { Self::Stage }
    }
}

/// The groups a volume is offered, in order.
pub fn groups_for(scalar: bool) -> &'static [PresetGroup] {
    if scalar { &[PresetGroup::Transfer, PresetGroup::Stage] } else { &[PresetGroup::Stage] }
}

/// The valid presets of `group`, project presets before user ones, each by name.
pub fn entries_of(entries: &[PresetEntry], group: PresetGroup) -> Vec<&PresetEntry> {
    let mut of_group: Vec<&PresetEntry> = entries.iter().filter(|e| e.error.is_none() && PresetGroup::of(e) == group).collect();
    of_group.sort_by(|a, b| (a.user, &a.name).cmp(&(b.user, &b.name)));
    of_group
}

/// Every preset offered for the volume, in the gallery's order.
pub fn offered(entries: &[PresetEntry], scalar: bool) -> Vec<&PresetEntry> {
    groups_for(scalar).iter().flat_map(|&g| entries_of(entries, g)).collect()
}

/// How many valid presets are not offered for the volume (an RGBA volume's
/// transfer-function presets).
pub fn left_out(entries: &[PresetEntry], scalar: bool) -> usize {
    entries.iter().filter(|e| e.error.is_none()).count() - offered(entries, scalar).len()
}

/// Why `preset` shows little of a volume whose values span `data_range`:
/// its transfer function's range lies wholly beside them (a CT window on an
/// MR volume), so every voxel takes the colour of one end of the TF.
pub fn transfer_misses_data(preset: &RenderParams, data_range: Option<[f32; 2]>) -> Option<String> {
    let ([lo, hi], [min, max]) = (preset.transfer.range?, data_range?);
    (hi < min || lo > max).then(|| format!("its TF range {lo} to {hi} misses the data's {min} to {max}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_ct_window_misses_an_mr_volume() {
        let ct = crate::preset::load(std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/presets/ct-bone.toml"))).unwrap();
        let note = transfer_misses_data(&ct, Some([0.0, 255.0])).expect("1100-2600 misses 0-255");
        assert!(note.contains("1100 to 2600") && note.contains("0 to 255"), "{note}");
        assert_eq!(transfer_misses_data(&ct, Some([-1000.0, 3000.0])), None);
        assert_eq!(transfer_misses_data(&ct, None), None, "RGBA volumes have no values to miss");
        assert_eq!(transfer_misses_data(&RenderParams::default(), Some([0.0, 1.0])), None, "no range: the data's");
    }

    fn entry(name: &str, sets_transfer: bool, user: bool) -> PresetEntry {
        PresetEntry { path: format!("{name}.toml").into(), name: name.to_owned(), description: None, error: None, user, sets_transfer }
    }

    #[test]
    fn scalar_volumes_get_the_transfer_presets_first() {
        let entries = vec![entry("4-composite", false, false), entry("mine", true, true), entry("ct-bone", true, false)];
        let names: Vec<_> = offered(&entries, true).iter().map(|e| e.name.as_str()).collect();
        assert_eq!(names, ["ct-bone", "mine", "4-composite"]);
        assert_eq!(left_out(&entries, true), 0);
    }

    #[test]
    fn rgba_volumes_get_only_the_stage_presets() {
        let mut broken = entry("broken", false, false);
        broken.error = Some("bad key".to_owned());
        let entries = vec![entry("ct-bone", true, false), entry("5-shadows", false, false), broken];
        let names: Vec<_> = offered(&entries, false).iter().map(|e| e.name.as_str()).collect();
        assert_eq!(names, ["5-shadows"]);
        assert_eq!(left_out(&entries, false), 1, "ct-bone; the broken file is not counted");
    }

    #[test]
    fn the_shipped_presets_fall_into_both_groups() {
        let state = crate::app::presets::PresetState::new(None);
        let transfer: Vec<_> = entries_of(&state.entries, PresetGroup::Transfer).iter().map(|e| e.name.clone()).collect();
        let stage: Vec<_> = entries_of(&state.entries, PresetGroup::Stage).iter().map(|e| e.name.clone()).collect();
        for name in ["ct-bone", "ct-soft-tissue", "ct-lung", "mr-default", "mip"] {
            assert!(transfer.contains(&name.to_owned()), "{name} in {transfer:?}");
        }
        for name in ["1-box", "5-shadows", "fast-preview"] {
            assert!(stage.contains(&name.to_owned()), "{name} in {stage:?}");
        }
    }
}
