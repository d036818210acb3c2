//! The cases of `volwb bench`: every combination of the lists asked for,
//! each validated as a preset.

use crate::params::{Mode, RenderParams, Skipping, Stage};
use crate::preset::{self, PresetError};

/// The lists a bench varies; an empty list means the base parameters' value
/// (for `sizes`: the default size).
#[derive(Clone, Debug, Default)]
pub struct CaseLists {
    pub stages: Vec<Stage>,
    pub steps: Vec<u32>,
    pub modes: Vec<Mode>,
    pub skipping: Vec<Skipping>,
    pub macrocell_sizes: Vec<u32>,
    pub light_volume_sizes: Vec<u32>,
    pub sizes: Vec<(u32, u32)>,
    /// Any other preset key, by its registry row (`--vary KEY=V1,V2`): each
    /// value is applied as `--set KEY=V` would be, innermost.
    pub vary: Vec<VaryAxis>,
}

/// One `--vary` axis: a key and its values, as TOML text.
#[derive(Clone, Debug, PartialEq)]
pub struct VaryAxis {
    pub key: String,
    pub values: Vec<String>,
}

impl VaryAxis {
    /// `KEY=V1,V2,...`; commas inside brackets or quotes belong to a value
    /// (`camera.target=[0,0,0],[0,0.5,0]`).
    pub fn parse(text: &str) -> Option<Self> {
        let (key, list) = text.split_once('=')?;
        let (mut values, mut current, mut depth, mut quoted) = (Vec::new(), String::new(), 0i32, false);
        for c in list.chars() {
            match c {
                '"' => quoted = !quoted,
                '[' if !quoted => depth += 1,
                ']' if !quoted => depth -= 1,
                ',' if !quoted && depth == 0 => {
                    values.push(std::mem::take(&mut current).trim().to_owned());
                    continue;
                }
                _ => {}
            }
            current.push(c);
        }
        values.push(current.trim().to_owned());
        let key = key.trim();
        (!key.is_empty() && values.iter().all(|v| !v.is_empty())).then(|| Self { key: key.to_owned(), values })
    }
}

/// Every combination of the axes' assignments (`KEY=V`), the first axis outermost.
fn assignments(axes: &[VaryAxis]) -> Vec<Vec<String>> {
    axes.iter().fold(vec![Vec::new()], |combos, axis| {
        combos
            .iter()
            .flat_map(|combo| {
                axis.values.iter().map(move |v| {
                    let mut next = combo.clone();
                    next.push(format!("{}={v}", axis.key));
                    next
                })
            })
            .collect()
    })
}

/// One case of a bench: its parameters and image size.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchCase {
    pub params: RenderParams,
    pub size: (u32, u32),
    /// The `--vary` assignments of this case (`density=4`).
    pub varied: Vec<String>,
}

impl BenchCase {
    /// Whether the case renders through a light volume (fast mode, stage 5).
    pub fn uses_light_volume(&self) -> bool {
        self.params.mode == Mode::Fast && self.params.stage == Stage::Shadows
    }
}

/// `list` or, when it is empty, the one default.
fn or_default<T: Clone>(list: &[T], default: T) -> Vec<T> {
    if list.is_empty() { vec![default] } else { list.to_vec() }
}

impl CaseLists {
    /// Every combination, size outermost, then stage, steps, mode, skipping,
    /// cell size and light-volume size. Variants of an acceleration appear
    /// only where it is used: naive takes the first skipping variant and cell
    /// size, skipping off the first cell size, and only fast stage 5 varies
    /// the light-volume size. Each case is re-validated through the preset
    /// rules (ranges, cell sizes). The `--vary` axes come innermost, each
    /// value applied through the registry as `--set` applies it.
    pub fn cases(&self, base: &RenderParams, default_size: (u32, u32)) -> Result<Vec<BenchCase>, PresetError> {
        let stages = or_default(&self.stages, base.stage);
        let steps_list = or_default(&self.steps, base.steps);
        let modes = or_default(&self.modes, base.mode);
        let skipping = or_default(&self.skipping, base.accel.skipping);
        let cells = or_default(&self.macrocell_sizes, base.accel.macrocell_size);
        let light_sizes = or_default(&self.light_volume_sizes, base.accel.light_volume_size);
        let sizes = or_default(&self.sizes, default_size);
        let varied = assignments(&self.vary);
        let mut cases = Vec::new();
        for &size in &sizes {
            for &stage in &stages {
                for &steps in &steps_list {
                    for &mode in &modes {
                        let skip_variants: &[Skipping] = if mode == Mode::Naive { &skipping[..1] } else { &skipping };
                        for &skip in skip_variants {
                            let cell_variants: &[u32] = if mode == Mode::Naive || skip == Skipping::Off { &cells[..1] } else { &cells };
                            for &cell in cell_variants {
                                let light_variants: &[u32] =
                                    if mode == Mode::Fast && stage == Stage::Shadows { &light_sizes } else { &light_sizes[..1] };
                                for &light in light_variants {
                                    for assigned in &varied {
                                        let mut params = base.clone();
                                        params.stage = stage;
                                        params.steps = steps;
                                        params.mode = mode;
                                        params.accel.skipping = skip;
                                        params.accel.macrocell_size = cell;
                                        params.accel.light_volume_size = light;
                                        for assignment in assigned {
                                            preset::apply_set(&mut params, assignment)?;
                                        }
                                        preset::from_toml_str(&preset::to_toml_string(&params), None)?;
                                        cases.push(BenchCase { params, size, varied: assigned.clone() });
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
        Ok(cases)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_lists_give_the_base_case() {
        let base = RenderParams::default();
        let cases = CaseLists::default().cases(&base, (32, 24)).unwrap();
        assert_eq!(cases, [BenchCase { params: base, size: (32, 24), varied: Vec::new() }]);
    }

    #[test]
    fn accelerations_vary_only_where_they_are_used() {
        let lists = CaseLists {
            stages: vec![Stage::Composite, Stage::Shadows],
            modes: vec![Mode::Naive, Mode::Faithful, Mode::Fast],
            skipping: vec![Skipping::Off, Skipping::Both],
            macrocell_sizes: vec![8, 16],
            light_volume_sizes: vec![32, 64],
            ..CaseLists::default()
        };
        let cases = lists.cases(&RenderParams::default(), (16, 16)).unwrap();
        let count = |stage, mode| cases.iter().filter(|c| c.params.stage == stage && c.params.mode == mode).count();
        // Naive: one. Faithful: off + both x 2 cells. Fast: the same, x 2 light sizes at stage 5 only.
        assert_eq!(
            [count(Stage::Composite, Mode::Naive), count(Stage::Composite, Mode::Faithful), count(Stage::Composite, Mode::Fast)],
            [1, 3, 3]
        );
        assert_eq!(
            [count(Stage::Shadows, Mode::Naive), count(Stage::Shadows, Mode::Faithful), count(Stage::Shadows, Mode::Fast)],
            [1, 3, 6]
        );
        assert!(cases.iter().filter(|c| c.uses_light_volume()).all(|c| c.params.stage == Stage::Shadows && c.params.mode == Mode::Fast));
    }

    #[test]
    fn vary_axes_combine_innermost_through_the_registry() {
        let axes = ["density=4,16", "camera.target=[0,0,0],[0, 0.5, 0]"].map(|t| VaryAxis::parse(t).unwrap());
        assert_eq!(axes[1].values, ["[0,0,0]", "[0, 0.5, 0]"]);
        let lists = CaseLists { modes: vec![Mode::Naive, Mode::Faithful], vary: axes.to_vec(), ..CaseLists::default() };
        let cases = lists.cases(&RenderParams::default(), (8, 8)).unwrap();
        assert_eq!(cases.len(), 8);
        assert_eq!(cases[1].varied, ["density=4", "camera.target=[0, 0.5, 0]"]);
        assert_eq!((cases[1].params.density, cases[1].params.camera.target.y), (4.0, 0.5));
        assert_eq!((cases[4].params.mode, cases[4].params.density), (Mode::Faithful, 4.0));
        // A value out of the row's range is the --set error, naming the key.
        let bad = CaseLists { vary: vec![VaryAxis::parse("density=-1").unwrap()], ..CaseLists::default() };
        assert!(bad.cases(&RenderParams::default(), (8, 8)).unwrap_err().to_string().contains("density"));
        assert_eq!(VaryAxis::parse("density="), None);
        assert_eq!(VaryAxis::parse("no equals"), None);
    }

    #[test]
    fn an_invalid_case_is_refused() {
        let lists =
            CaseLists { macrocell_sizes: vec![5], skipping: vec![Skipping::Cells], modes: vec![Mode::Faithful], ..CaseLists::default() };
        assert!(lists.cases(&RenderParams::default(), (8, 8)).is_err());
    }
}
