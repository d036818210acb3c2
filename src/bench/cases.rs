//! The cases of `volwb bench`: every combination of the lists asked for,
//! each validated as a preset.

use crate::params::{Mode, RenderParams, Skipping, Stage};
use crate::preset::{self, PresetError};
use crate::registry::{self, Param, Value};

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

/// A bench's lists that cannot make the cases they ask for.
#[derive(Debug, thiserror::Error)]
pub enum CaseError {
    /// A case, or a `--vary` value, is not a valid preset.
    #[error(transparent)]
    Preset(#[from] PresetError),
    #[error("--vary {key} is given twice: give all its values in one list")]
    Twice { key: String },
    #[error("--vary {key} and {flag} both vary {key}: give its values in one of them")]
    Both { key: String, flag: &'static str },
    #[error("--vary {key}: {why}, so its cases would all render the same image")]
    ChangesNothing { key: String, why: String },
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

/// The typed lists' keys and flags, in axis order.
const TYPED_FLAGS: [(&str, &str); 6] = [
    ("stage", "--stages"),
    ("steps", "--steps-list"),
    ("mode", "--modes"),
    ("skipping", "--skipping"),
    ("macrocell_size", "--cells"),
    ("light_volume_size", "--light-sizes"),
];

/// One axis of the expansion: a key and its values, each applied in turn.
struct Axis<'a> {
    /// The key's row (`None` for a key inside a custom table: `camera.target`).
    row: Option<&'static Param>,
    values: AxisValues<'a>,
}

enum AxisValues<'a> {
    /// From the typed lists (`--stages`, `--modes`, ...).
    Typed(Vec<Value>),
    /// From `--vary KEY=...`: TOML text, applied as `--set` applies it and
    /// recorded in the case's `varied`.
    Text(&'a VaryAxis),
}

impl Axis<'_> {
    fn typed(key: &str, values: Vec<Value>) -> Option<Self> {
        let row = registry::param(key).expect("a typed axis is a registry row");
        (!values.is_empty()).then_some(Self { row: Some(row), values: AxisValues::Typed(values) })
    }

    fn len(&self) -> usize {
        match &self.values {
            AxisValues::Typed(values) => values.len(),
            AxisValues::Text(axis) => axis.values.len(),
        }
    }

    /// Applies value `index` to `params` (a `--vary` value is also recorded in `varied`).
    fn apply(&self, index: usize, params: &mut RenderParams, varied: &mut Vec<String>) -> Result<(), PresetError> {
        match &self.values {
            AxisValues::Typed(values) => {
                if let Some(row) = self.row {
                    row.set(params, values[index]);
                }
            }
            AxisValues::Text(axis) => {
                let assignment = format!("{}={}", axis.key, axis.values[index]);
                preset::apply_set(params, &assignment)?;
                varied.push(assignment);
            }
        }
        Ok(())
    }
}

impl CaseLists {
    /// The axes in order, outermost first: stage, steps, mode, skipping, cell
    /// size, light-volume size, then the `--vary` axes (an empty list is no axis).
    fn axes(&self) -> Vec<Axis<'_>> {
        TYPED_FLAGS
            .iter()
            .zip(self.typed_values())
            .filter_map(|(&(key, _), values)| Axis::typed(key, values))
            .chain(self.vary.iter().map(|axis| Axis { row: registry::param(&axis.key), values: AxisValues::Text(axis) }))
            .collect()
    }

    /// The typed lists' values, in the order of [`TYPED_FLAGS`].
    fn typed_values(&self) -> [Vec<Value>; 6] {
        let choices = |list: &mut dyn Iterator<Item = usize>| list.map(Value::Choice).collect();
        let ints = |list: &[u32]| list.iter().map(|&n| Value::Int(n)).collect();
        [
            choices(&mut self.stages.iter().map(|&s| s as usize)),
            ints(&self.steps),
            choices(&mut self.modes.iter().map(|&m| m as usize)),
            choices(&mut self.skipping.iter().map(|&s| s as usize)),
            ints(&self.macrocell_sizes),
            ints(&self.light_volume_sizes),
        ]
    }

    /// A key `--vary`ed twice, or also by its typed list.
    fn check_vary_keys(&self) -> Result<(), CaseError> {
        let typed = self.typed_values();
        for (i, axis) in self.vary.iter().enumerate() {
            if self.vary[..i].iter().any(|earlier| earlier.key == axis.key) {
                return Err(CaseError::Twice { key: axis.key.clone() });
            }
            if let Some(((_, flag), _)) = TYPED_FLAGS.iter().zip(&typed).find(|((key, _), values)| *key == axis.key && !values.is_empty()) {
                return Err(CaseError::Both { key: axis.key.clone(), flag });
            }
        }
        Ok(())
    }

    /// Every combination, size outermost, then the axes in order (see
    /// [`Self::axes`]). A key's values are varied only in the cases where the
    /// key is used (its registry row's [`Param::is_used`]): elsewhere the case
    /// takes its first value, so naive takes the first skipping variant and
    /// cell size, skipping off the first cell size, only fast stage 5 varies
    /// the light-volume size, and only stage 5 the shadow steps. Each case is
    /// re-validated through the preset rules (ranges, cell sizes).
    ///
    /// A `--vary` key given twice, or also by its typed list, is an error, and
    /// so is a `--vary` axis of several values that no case varies.
    pub fn cases(&self, base: &RenderParams, default_size: (u32, u32)) -> Result<Vec<BenchCase>, CaseError> {
        self.check_vary_keys()?;
        let mut partial = vec![(base.clone(), Vec::new())];
        for axis in self.axes() {
            let mut next = Vec::new();
            let mut varied_anywhere = false;
            for (params, varied) in partial {
                let used = axis.row.is_none_or(|row| row.is_used(&params));
                varied_anywhere |= used;
                for index in 0..if used { axis.len() } else { 1 } {
                    let (mut params, mut varied) = (params.clone(), varied.clone());
                    axis.apply(index, &mut params, &mut varied)?;
                    next.push((params, varied));
                }
            }
            if let (AxisValues::Text(vary), false) = (&axis.values, varied_anywhere)
                && vary.values.len() > 1
            {
                return Err(CaseError::ChangesNothing { key: vary.key.clone(), why: "no case uses the key".to_owned() });
            }
            partial = next;
        }
        for (params, _) in &partial {
            preset::from_toml_str(&preset::to_toml_string(params), None)?;
        }
        let sizes = if self.sizes.is_empty() { vec![default_size] } else { self.sizes.clone() };
        Ok(sizes
            .iter()
            .flat_map(|&size| {
                partial.iter().map(move |(params, varied)| BenchCase { params: params.clone(), size, varied: varied.clone() })
            })
            .collect())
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
    fn vary_axes_vary_only_where_their_key_is_used() {
        let vary = |t: &str| VaryAxis::parse(t).unwrap();
        let lists = CaseLists {
            stages: vec![Stage::Composite, Stage::Shadows],
            vary: vec![vary("shadow_steps=8,16"), vary("jitter=false,true"), vary("jitter_seed=1,2")],
            ..CaseLists::default()
        };
        let cases = lists.cases(&RenderParams::default(), (8, 8)).unwrap();
        let count = |stage| cases.iter().filter(|c| c.params.stage == stage).count();
        // Composite: one shadow step count; jitter off takes the first seed only, on both.
        assert_eq!([count(Stage::Composite), count(Stage::Shadows)], [3, 6]);
        let composite: Vec<_> = cases.iter().filter(|c| c.params.stage == Stage::Composite).map(|c| c.varied.join(" ")).collect();
        assert_eq!(
            composite,
            [
                "shadow_steps=8 jitter=false jitter_seed=1",
                "shadow_steps=8 jitter=true jitter_seed=1",
                "shadow_steps=8 jitter=true jitter_seed=2"
            ]
        );
        // Shading lights the composite stages (iso is always lit, MIP never);
        // the iso value is the isosurface's alone.
        let lists = CaseLists {
            stages: vec![Stage::Composite, Stage::Mip, Stage::Iso],
            vary: vec![vary("shading=false,true"), vary("iso_value=0.3,0.6")],
            ..CaseLists::default()
        };
        let cases = lists.cases(&RenderParams::default(), (8, 8)).unwrap();
        let varied = |stage| cases.iter().filter(|c| c.params.stage == stage).map(|c| c.varied.join(" ")).collect::<Vec<_>>();
        assert_eq!(varied(Stage::Composite), ["shading=false iso_value=0.3", "shading=true iso_value=0.3"]);
        assert_eq!(varied(Stage::Mip), ["shading=false iso_value=0.3"]);
        assert_eq!(varied(Stage::Iso), ["shading=false iso_value=0.3", "shading=false iso_value=0.6"]);
        // A key inside a custom table has no row: always varied.
        let lists = CaseLists { vary: vec![vary("camera.distance=2,3")], ..CaseLists::default() };
        assert_eq!(lists.cases(&RenderParams::default(), (8, 8)).unwrap().len(), 2);
    }

    #[test]
    fn vary_axes_that_cannot_make_distinct_cases_are_refused() {
        let vary = |t: &str| VaryAxis::parse(t).unwrap();
        let refused = |lists: CaseLists| lists.cases(&RenderParams::default(), (8, 8)).unwrap_err().to_string();
        let twice = refused(CaseLists { vary: vec![vary("density=4"), vary("density=8")], ..CaseLists::default() });
        assert!(twice.contains("--vary density is given twice"), "{twice}");
        let both = refused(CaseLists { stages: vec![Stage::Box], vary: vec![vary("stage=composite,shadows")], ..CaseLists::default() });
        assert!(both.contains("--vary stage and --stages"), "{both}");
        for key in ["description=a,b", "volume=a,b", "shadow_steps=4,8"] {
            let lists = CaseLists { stages: vec![Stage::Composite], vary: vec![vary(key)], ..CaseLists::default() };
            let nothing = refused(lists);
            assert!(nothing.contains("no case uses the key"), "{key}: {nothing}");
        }
        // One value, or a key some case uses, is fine.
        let lists = CaseLists { stages: vec![Stage::Composite], vary: vec![vary("description=a")], ..CaseLists::default() };
        assert_eq!(lists.cases(&RenderParams::default(), (8, 8)).unwrap().len(), 1);
        let lists =
            CaseLists { stages: vec![Stage::Composite, Stage::Shadows], vary: vec![vary("shadow_steps=4,8")], ..CaseLists::default() };
        assert_eq!(lists.cases(&RenderParams::default(), (8, 8)).unwrap().len(), 3);
    }

    #[test]
    fn an_invalid_case_is_refused() {
        let lists =
            CaseLists { macrocell_sizes: vec![5], skipping: vec![Skipping::Cells], modes: vec![Mode::Faithful], ..CaseLists::default() };
        assert!(lists.cases(&RenderParams::default(), (8, 8)).is_err());
    }
}
