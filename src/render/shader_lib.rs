//! The shader library: WGSL split into files joined by `#include`, built in
//! with `include_str!` or read from `shaders/` on disk (hot reload).
//!
//! A line `#include "path.wgsl"` (path relative to the including file) is
//! replaced by that file's text; each file comes in at most once, and a cycle
//! or a missing file is an error naming the including file and line. A line
//! `#include "registry:NAME"` is replaced by WGSL generated in Rust from the
//! GPU interface's tables and the parameter registry ([`generated`]: the
//! uniform struct, the stage and mode numbers, the bindings, the switch
//! keys' pipeline constants); it is not a file, so hot reload does not watch it. The
//! joined source carries `// #line N "shaders/FILE"` comments (the next line
//! is line N of FILE), so any joined source maps naga's `wgsl:LINE:COL` back
//! to the file it came from ([`origin`], [`relocate`]), even one edited after
//! joining.

use std::path::Path;

/// Where the shader files live in the source tree.
pub const SHADER_DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/shaders");

/// How file names appear in the joined source and in errors: `shaders/` and
/// the path under it.
const DISPLAY_ROOT: &str = "shaders";

/// Every file of the raymarch shader as built into the binary: (path under
/// `shaders/`, source).
pub const BUILTIN_FILES: &[(&str, &str)] = &[
    ("raymarch.wgsl", include_str!("../../shaders/raymarch.wgsl")),
    ("raymarch/prelude.wgsl", include_str!("../../shaders/raymarch/prelude.wgsl")),
    ("raymarch/classify.wgsl", include_str!("../../shaders/raymarch/classify.wgsl")),
    ("raymarch/skipping.wgsl", include_str!("../../shaders/raymarch/skipping.wgsl")),
    ("raymarch/lighting.wgsl", include_str!("../../shaders/raymarch/lighting.wgsl")),
    ("raymarch/stages/course.wgsl", include_str!("../../shaders/raymarch/stages/course.wgsl")),
    ("raymarch/stages/projection.wgsl", include_str!("../../shaders/raymarch/stages/projection.wgsl")),
    ("raymarch/stages/iso.wgsl", include_str!("../../shaders/raymarch/stages/iso.wgsl")),
    ("raymarch/stages/slabs.wgsl", include_str!("../../shaders/raymarch/stages/slabs.wgsl")),
];

#[derive(thiserror::Error, Debug, Clone, PartialEq, Eq)]
pub enum IncludeError {
    #[error("{file}: {reason}")]
    Read { file: String, reason: ShaderFileError },
    #[error("{file}:{line}: cannot include \"{include}\": {reason}")]
    Missing { file: String, line: usize, include: String, reason: ShaderFileError },
    #[error("{file}:{line}: including \"{include}\" makes a cycle ({chain})")]
    Cycle { file: String, line: usize, include: String, chain: String },
    #[error("{file}:{line}: malformed include (expected #include \"path.wgsl\")")]
    Malformed { file: String, line: usize },
}

/// Why one shader file could not be read or included.
#[derive(thiserror::Error, Debug, Clone, PartialEq, Eq)]
pub enum ShaderFileError {
    #[error("no such built-in shader file")]
    NotBuiltIn,
    /// `reason`: the I/O error's text (kept as text so the error compares and clones).
    #[error("{}: {reason}", path.display())]
    Io { path: std::path::PathBuf, reason: String },
    #[error("outside shaders/")]
    OutsideRoot,
    #[error("no such generated include (registry:uniforms, registry:stages, registry:bindings, registry:switches)")]
    NoSuchGenerated,
}

/// A shader joined from its files.
#[derive(Clone, Debug)]
pub struct Joined {
    /// The WGSL, with `// #line` comments where a file starts or resumes.
    pub source: String,
    /// Every file it was joined from (paths under `shaders/`), the entry first.
    pub files: Vec<String>,
}

/// `shaders/PATH`, as files are named in the joined source and in errors.
pub fn display_name(path: &str) -> String {
    format!("{DISPLAY_ROOT}/{path}")
}

/// Joins `entry` and what it includes, reading each file (a path under
/// `shaders/`, `/`-separated) with `load` (`Err` says why it cannot be read).
pub fn resolve(entry: &str, mut load: impl FnMut(&str) -> Result<String, ShaderFileError>) -> Result<Joined, IncludeError> {
    let text = load(entry).map_err(|reason| IncludeError::Read { file: display_name(entry), reason })?;
    let mut joiner = Joiner { source: String::new(), files: Vec::new(), generated: Vec::new(), stack: Vec::new() };
    joiner.add(entry, &text, &mut load)?;
    Ok(Joined { source: joiner.source, files: joiner.files })
}

/// [`resolve`] from [`BUILTIN_FILES`].
pub fn resolve_builtin(entry: &str) -> Result<Joined, IncludeError> {
    resolve(entry, builtin_file)
}

/// [`resolve`] from the files under `dir` on disk.
pub fn resolve_dir(dir: &Path, entry: &str) -> Result<Joined, IncludeError> {
    resolve(entry, |path| {
        let file = dir.join(path);
        std::fs::read_to_string(&file).map_err(|e| ShaderFileError::Io { path: file, reason: e.to_string() })
    })
}

/// A built-in file's source.
pub fn builtin_file(path: &str) -> Result<String, ShaderFileError> {
    BUILTIN_FILES.iter().find(|(p, _)| *p == path).map(|(_, source)| (*source).to_owned()).ok_or(ShaderFileError::NotBuiltIn)
}

/// The WGSL of the generated include `registry:NAME`; `None` for an unknown
/// name. `uniforms`: the uniform struct ([`super::gpu_data::wgsl_uniforms`]);
/// `stages`: the stage and mode numbers, and the projections' coarse cell
/// factor; `bindings`: the `@group @binding` declarations
/// ([`super::slots::wgsl_bindings`]); `switches`: the registry's switch keys
/// as pipeline constants.
pub fn generated(name: &str) -> Option<String> {
    match name {
        "uniforms" => Some(super::gpu_data::wgsl_uniforms()),
        "stages" => Some(super::gpu_data::wgsl_stage_mode_constants()),
        "bindings" => Some(super::slots::wgsl_bindings()),
        "switches" => Some(super::gpu_data::wgsl_switch_constants()),
        _ => None,
    }
}

const GENERATED_PREFIX: &str = "registry:";

struct Joiner {
    source: String,
    files: Vec<String>,
    /// The generated includes joined so far (`registry:uniforms`).
    generated: Vec<String>,
    /// The files being joined, outermost first (for cycles).
    stack: Vec<String>,
}

impl Joiner {
    fn add(&mut self, path: &str, text: &str, load: &mut impl FnMut(&str) -> Result<String, ShaderFileError>) -> Result<(), IncludeError> {
        self.files.push(path.to_owned());
        self.stack.push(path.to_owned());
        self.line_marker(1, path);
        for (index, line) in text.lines().enumerate() {
            let number = index + 1;
            let Some(rest) = line.trim_start().strip_prefix("#include") else {
                self.source.push_str(line);
                self.source.push('\n');
                continue;
            };
            let malformed = || IncludeError::Malformed { file: display_name(path), line: number };
            let include =
                rest.trim().strip_prefix('"').and_then(|r| r.strip_suffix('"')).filter(|r| !r.is_empty()).ok_or_else(malformed)?;
            if let Some(name) = include.strip_prefix(GENERATED_PREFIX) {
                self.add_generated(include, name).map_err(|reason| IncludeError::Missing {
                    file: display_name(path),
                    line: number,
                    include: include.to_owned(),
                    reason,
                })?;
                self.line_marker(number + 1, path);
                continue;
            }
            let target = join_relative(path, include).ok_or_else(|| IncludeError::Missing {
                file: display_name(path),
                line: number,
                include: include.to_owned(),
                reason: ShaderFileError::OutsideRoot,
            })?;
            if self.stack.contains(&target) {
                let mut chain: Vec<String> = self.stack.iter().skip_while(|f| **f != target).map(|f| display_name(f)).collect();
                chain.push(display_name(&target));
                return Err(IncludeError::Cycle {
                    file: display_name(path),
                    line: number,
                    include: include.to_owned(),
                    chain: chain.join(" -> "),
                });
            }
            if !self.files.contains(&target) {
                let text = load(&target).map_err(|reason| IncludeError::Missing {
                    file: display_name(path),
                    line: number,
                    include: include.to_owned(),
                    reason,
                })?;
                self.add(&target, &text, load)?;
            }
            self.line_marker(number + 1, path);
        }
        self.stack.pop();
        Ok(())
    }

    /// Joins the generated include `include` (`registry:NAME`), once.
    fn add_generated(&mut self, include: &str, name: &str) -> Result<(), ShaderFileError> {
        if self.generated.iter().any(|g| g == include) {
            return Ok(());
        }
        let text = generated(name).ok_or(ShaderFileError::NoSuchGenerated)?;
        self.generated.push(include.to_owned());
        self.source.push_str(&format!("{MARKER}1 \"{include} (generated in src/render/)\"\n"));
        self.source.push_str(&text);
        Ok(())
    }

    fn line_marker(&mut self, line: usize, path: &str) {
        self.source.push_str(&format!("{MARKER}{line} \"{}\"\n", display_name(path)));
    }
}

const MARKER: &str = "// #line ";

/// `include` relative to the directory of `from` (both under `shaders/`),
/// with `.` and `..` resolved; `None` if it leaves `shaders/`.
fn join_relative(from: &str, include: &str) -> Option<String> {
    let mut parts: Vec<&str> = from.split('/').collect();
    parts.pop();
    for part in include.split('/') {
        match part {
            "" | "." => {}
            ".." => {
                parts.pop()?;
            }
            _ => parts.push(part),
        }
    }
    Some(parts.join("/"))
}

/// Where line `line` (1-based) of a joined source came from: (file as named
/// in the source, line in it); `None` for a source without `// #line`
/// comments before that line.
pub fn origin(source: &str, line: usize) -> Option<(String, usize)> {
    let mut current: Option<(&str, usize)> = None;
    for (index, text) in source.lines().enumerate().take(line) {
        if let Some(rest) = text.strip_prefix(MARKER)
            && let Some(marker) = rest.split_once(' ').and_then(|(n, f)| Some((f.strip_prefix('"')?.strip_suffix('"')?, n.parse().ok()?)))
        {
            current = Some(marker);
            continue;
        }
        if let Some((file, next)) = current.as_mut() {
            if index + 1 == line {
                return Some(((*file).to_owned(), *next));
            }
            *next += 1;
        }
    }
    None
}

/// `message` (naga's, about `source`) with each `wgsl:LINE` location in the
/// joined source rewritten to the file and line it came from.
pub fn relocate(source: &str, message: &str) -> String {
    const TAG: &str = "wgsl:";
    let mut out = String::with_capacity(message.len());
    let mut rest = message;
    while let Some(at) = rest.find(TAG) {
        let before = &rest[..at];
        let after = &rest[at + TAG.len()..];
        let digits = after.bytes().take_while(u8::is_ascii_digit).count();
        let standalone = !before.ends_with(|c: char| c.is_alphanumeric() || c == '.' || c == '/' || c == '_');
        let found = (standalone && digits > 0).then(|| after[..digits].parse().ok()).flatten().and_then(|line| origin(source, line));
        out.push_str(before);
        match found {
            Some((file, line)) => out.push_str(&format!("{file}:{line}")),
            None => out.push_str(&rest[at..at + TAG.len() + digits]),
        }
        rest = &after[digits..];
    }
    out.push_str(rest);
    out
}
