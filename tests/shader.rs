//! The WGSL without a GPU: the joined shader parses and validates with naga,
//! its uniform struct has exactly the layout of `RaymarchUniforms`, and its
//! bindings sit at the slots the Rust side binds.

use std::mem::{offset_of, size_of};

use std::collections::HashMap;

use volwb::app::hot_reload::ShaderWatcher;
use volwb::registry;
use volwb::render::gpu_data::{KEY_WORDS, RaymarchUniforms};
use volwb::render::raymarch::{SHADER_ENTRY, SHADER_PATH, SHADER_SOURCE, slots, validate_raymarch_wgsl, validate_wgsl};
use volwb::render::shader_lib::{self, BUILTIN_FILES, SHADER_DIR};

#[test]
fn shader_validates() {
    validate_wgsl(&SHADER_SOURCE, SHADER_PATH).unwrap_or_else(|e| panic!("{e}"));
}

/// Every `.wgsl` file under `dir`, as `/`-separated paths relative to it, sorted.
fn wgsl_files(dir: &std::path::Path, under: &str, out: &mut Vec<String>) {
    for entry in std::fs::read_dir(dir.join(under)).unwrap() {
        let entry = entry.unwrap();
        let name = entry.file_name().into_string().unwrap();
        let rel = if under.is_empty() { name.clone() } else { format!("{under}/{name}") };
        if entry.file_type().unwrap().is_dir() {
            wgsl_files(dir, &rel, out);
        } else if name.ends_with(".wgsl") {
            out.push(rel);
        }
    }
    out.sort();
}

/// The `#include "..."` targets of a file's text, in order, with their line numbers.
fn includes_of(text: &str) -> Vec<(usize, String)> {
    text.lines()
        .enumerate()
        .filter_map(|(i, l)| {
            let rest = l.trim_start().strip_prefix("#include")?;
            let target = rest.trim().strip_prefix('"').and_then(|r| r.strip_suffix('"'));
            Some((i + 1, target.unwrap_or_else(|| panic!("line {}: malformed include {l:?}", i + 1)).to_owned()))
        })
        .collect()
}

/// `include` relative to the folder of `from`, `.` and `..` resolved (written here, not the
/// resolver's).
fn relative(from: &str, include: &str) -> String {
    let mut parts: Vec<&str> = from.split('/').collect();
    parts.pop();
    for part in include.split('/') {
        match part {
            "." | "" => {}
            ".." => assert!(parts.pop().is_some(), "{include} from {from} leaves shaders/"),
            p => parts.push(p),
        }
    }
    parts.join("/")
}

/// A join of `path` as shader_lib's docs describe it, from the files on disk: each include line
/// replaced by the file's text the first time, by nothing after; generated includes once.
fn join_from_disk(path: &str, seen: &mut Vec<String>, out: &mut String) {
    seen.push(path.to_owned());
    let text = std::fs::read_to_string(std::path::Path::new(SHADER_DIR).join(path)).unwrap();
    let includes: HashMap<usize, String> = includes_of(&text).into_iter().collect();
    for (i, line) in text.lines().enumerate() {
        match includes.get(&(i + 1)) {
            None => {
                out.push_str(line);
                out.push('\n');
            }
            Some(target) => {
                if let Some(name) = target.strip_prefix("registry:") {
                    if !seen.iter().any(|s| s == target) {
                        seen.push(target.clone());
                        out.push_str(&shader_lib::generated(name).unwrap());
                    }
                    continue;
                }
                let target = relative(path, target);
                if !seen.contains(&target) {
                    join_from_disk(&target, seen, out);
                }
            }
        }
    }
}

#[test]
fn builtin_shader_is_a_fresh_join_of_the_files_on_disk() {
    let dir = std::path::Path::new(SHADER_DIR);
    // Every include of every shader file resolves: to a file on disk, or a generated include.
    let mut all = Vec::new();
    wgsl_files(dir, "", &mut all);
    assert!(all.len() >= 9, "{all:?}");
    for file in &all {
        for (line, target) in includes_of(&std::fs::read_to_string(dir.join(file)).unwrap()) {
            match target.strip_prefix("registry:") {
                Some(name) => assert!(shader_lib::generated(name).is_some(), "shaders/{file}:{line}: no generated {target}"),
                None => assert!(dir.join(relative(file, &target)).is_file(), "shaders/{file}:{line}: {target} is not a file"),
            }
        }
    }
    // The built-in source, its line markers dropped, is the join made here from the disk.
    let (mut seen, mut fresh) = (Vec::new(), String::new());
    join_from_disk(SHADER_ENTRY, &mut seen, &mut fresh);
    let builtin: Vec<&str> = SHADER_SOURCE.lines().filter(|l| !l.starts_with("// #line ")).collect();
    let fresh: Vec<&str> = fresh.lines().collect();
    assert_eq!(builtin.len(), fresh.len(), "line count of the built-in join against a fresh one");
    for (k, (b, f)) in builtin.iter().zip(&fresh).enumerate() {
        assert_eq!(b, f, "code line {k} of the built-in shader differs from the files on disk");
    }
    // Every file under shaders/raymarch is part of the shader, once, and built in with the
    // text it has on disk.
    let files: Vec<&String> = seen.iter().filter(|s| !s.starts_with("registry:")).collect();
    let mut raymarch: Vec<&String> = all.iter().filter(|f| f.starts_with("raymarch/") || *f == SHADER_ENTRY).collect();
    raymarch.sort();
    let mut reached = files.clone();
    reached.sort();
    assert_eq!(reached, raymarch, "the files the shader includes against the files under shaders/raymarch");
    for file in files {
        let built: Vec<&str> = BUILTIN_FILES.iter().filter(|(p, _)| p == file).map(|(_, s)| *s).collect();
        assert_eq!(built.len(), 1, "{file} in BUILTIN_FILES");
        assert_eq!(built[0], std::fs::read_to_string(dir.join(file)).unwrap(), "{file}: built in against on disk");
        // Its text comes in once: a line of its own, unique to it, is in the joined source once.
        let text = std::fs::read_to_string(dir.join(file)).unwrap();
        if let Some(line) = text.lines().find(|l| l.trim().starts_with("fn ") || l.trim().starts_with("struct ")) {
            let count = builtin.iter().filter(|b| *b == &line).count();
            assert_eq!(count, 1, "{file}: {line:?} is in the joined shader {count} times");
        }
    }
    assert_eq!(BUILTIN_FILES.len(), raymarch.len(), "BUILTIN_FILES holds the raymarch files and nothing else");
}

#[test]
fn broken_shader_is_a_readable_error() {
    // A module's line, broken through the resolver: the error names the
    // module and the line in it.
    let file = "raymarch/skipping.wgsl";
    let line = "let length = tmax - tmin;";
    let text = shader_lib::builtin_file(file).unwrap();
    let number = text.lines().position(|l| l.trim() == line).expect("the test breaks this line of skipping.wgsl") + 1;
    let broken = text.replace(line, "let length = tmax - ;");
    let joined =
        shader_lib::resolve(SHADER_ENTRY, |path| if path == file { Ok(broken.clone()) } else { shader_lib::builtin_file(path) }).unwrap();
    let err = validate_wgsl(&joined.source, "raymarch.wgsl").unwrap_err().to_string();
    let place = format!("shader raymarch.wgsl: shaders/raymarch/skipping.wgsl:{number}:");
    assert!(err.starts_with(&place), "{place}\n{err}");
    assert!(err.contains("expected"), "{err}");
    assert!(err.contains(&format!("┌─ shaders/raymarch/skipping.wgsl:{number}:")), "naga's location is rewritten: {err}");
    // A type error is located too.
    let file = "raymarch/stages/iso.wgsl";
    let text = shader_lib::builtin_file(file).unwrap();
    let line = "var hit: u32;";
    assert!(text.contains(line), "the test breaks this line of iso.wgsl: {line}");
    let broken = text.replace(line, "var hit: f32;");
    let joined =
        shader_lib::resolve(SHADER_ENTRY, |path| if path == file { Ok(broken.clone()) } else { shader_lib::builtin_file(path) }).unwrap();
    let err = validate_wgsl(&joined.source, "raymarch.wgsl").unwrap_err().to_string();
    assert!(err.starts_with("shader raymarch.wgsl: shaders/raymarch/stages/iso.wgsl:"), "{err}");
}

#[test]
fn a_broken_include_names_the_file_and_line() {
    let entry = shader_lib::builtin_file(SHADER_ENTRY).unwrap().replace("raymarch/stages/iso.wgsl", "raymarch/stages/isosurface.wgsl");
    let number = entry.lines().position(|l| l.contains("isosurface.wgsl")).unwrap() + 1;
    let err =
        shader_lib::resolve(SHADER_ENTRY, |path| if path == SHADER_ENTRY { Ok(entry.clone()) } else { shader_lib::builtin_file(path) })
            .unwrap_err()
            .to_string();
    assert!(err.starts_with(&format!("shaders/raymarch.wgsl:{number}: cannot include \"raymarch/stages/isosurface.wgsl\"")), "{err}");
}

#[test]
fn binding_slots_match_rust() {
    let module = naga::front::wgsl::parse_str(&SHADER_SOURCE).unwrap();
    let mut bound = Vec::new();
    for (_, global) in module.global_variables.iter() {
        let Some(binding) = &global.binding else { continue };
        let name = global.name.as_deref().unwrap_or("?");
        let row = slots::BINDINGS.iter().find(|b| b.global == name).unwrap_or_else(|| panic!("`{name}` has no row in slots::BINDINGS"));
        assert_eq!((binding.group, binding.binding), (row.group, row.binding), "@group/@binding of `{name}`");
        // The WGSL type is what the layout entry binds.
        let inner = &module.types[global.ty].inner;
        match row.resource {
            slots::Resource::Uniforms => assert!(matches!(inner, naga::TypeInner::Struct { .. }), "`{name}`: {inner:?}"),
            slots::Resource::Sampler => assert!(matches!(inner, naga::TypeInner::Sampler { comparison: false }), "`{name}`: {inner:?}"),
            slots::Resource::Texture(dim, sample) => {
                let naga::TypeInner::Image { dim: naga_dim, class: naga::ImageClass::Sampled { kind, multi: false }, .. } = *inner else {
                    panic!("`{name}` is not a sampled texture: {inner:?}");
                };
                let dims = match dim {
                    wgpu::TextureViewDimension::D2 => naga::ImageDimension::D2,
                    _ => naga::ImageDimension::D3,
                };
                assert_eq!(naga_dim, dims, "dimension of `{name}`");
                let uint = sample == wgpu::TextureSampleType::Uint;
                assert_eq!(kind == naga::ScalarKind::Uint, uint, "sample type of `{name}`");
            }
            slots::Resource::Storage3d(_) => {
                let is_storage = matches!(inner, naga::TypeInner::Image { class: naga::ImageClass::Storage { .. }, .. });
                assert!(is_storage, "`{name}`: {inner:?}");
            }
        }
        bound.push(name.to_owned());
    }
    for row in &slots::BINDINGS {
        assert!(bound.iter().any(|b| b == row.global), "slots names `{}`, which the shader does not bind", row.global);
        let same_slot = slots::BINDINGS.iter().filter(|b| (b.group, b.binding) == (row.group, row.binding)).count();
        assert_eq!(same_slot, 1, "`{}` shares its slot", row.global);
        assert!(!row.layouts.is_empty(), "`{}` is in no layout", row.global);
    }
    // The table uses the named constants, one per global.
    assert_eq!(slots::BINDINGS.iter().find(|b| b.global == "u").unwrap().binding, slots::UNIFORMS);
    assert_eq!(slots::BINDINGS.iter().find(|b| b.global == "light_volume_out").unwrap().binding, slots::LIGHT_VOLUME_OUT);
}

#[test]
fn uniform_layout_matches_rust() {
    let module = naga::front::wgsl::parse_str(&SHADER_SOURCE).unwrap();
    let (_, global) = module.global_variables.iter().find(|(_, g)| g.name.as_deref() == Some("u")).expect("uniform `u`");
    let naga::TypeInner::Struct { members, span } = &module.types[global.ty].inner else {
        panic!("`u` is not a struct");
    };
    assert_eq!(*span as usize, size_of::<RaymarchUniforms>(), "struct size");
    // The rows of the Rust table, at their offsets and of their sizes.
    let derived: Vec<(&str, usize)> = RaymarchUniforms::DERIVED.iter().map(|row| (row.name, row.offset)).collect();
    assert!(derived.iter().any(|(n, _)| *n == "eye") && derived.iter().any(|(n, _)| *n == "coarse_base"), "{derived:?}");
    for (member, row) in members.iter().zip(RaymarchUniforms::DERIVED) {
        let size = module.types[member.ty].inner.size(module.to_ctx()) as usize;
        assert_eq!(size, row.size, "size of {}", row.name);
    }
    // Then the registry's uniform keys, a word each in registry order, and the padding.
    let keys_at = offset_of!(RaymarchUniforms, keys);
    let key_names: Vec<String> = registry::uniform_rows()
        .map(|row| row.shader_name())
        .chain((registry::uniform_count()..KEY_WORDS).map(|pad| format!("_key_pad{pad}")))
        .collect();
    let keys = key_names.iter().enumerate().map(|(i, name)| (name.as_str(), keys_at + 4 * i));
    let derived_count = derived.len();
    let rust_offsets: Vec<(&str, usize)> = derived.into_iter().chain(keys).collect();
    assert_eq!(keys_at, rust_offsets[derived_count - 1].1 + RaymarchUniforms::DERIVED[derived_count - 1].size, "keys follow the rows");
    assert!(key_names.iter().any(|n| n == "steps") && key_names.iter().any(|n| n == "shininess"), "{key_names:?}");
    assert_eq!(members.len(), rust_offsets.len(), "member count");
    for (member, (name, offset)) in members.iter().zip(rust_offsets) {
        assert_eq!(member.name.as_deref(), Some(name), "member order");
        assert_eq!(member.offset as usize, offset, "offset of {name}");
    }
    // A float key is an f32, every other kind a u32 (the words KeyUniforms writes).
    for (member, row) in members[derived_count..].iter().zip(registry::uniform_rows()) {
        let naga::TypeInner::Scalar(scalar) = module.types[member.ty].inner else { panic!("{} is not a scalar", row.key) };
        let float = matches!(row.kind, registry::Kind::Float { .. });
        assert_eq!(scalar.kind == naga::ScalarKind::Float, float, "type of {}", row.key);
        assert_eq!(scalar.width, 4, "width of {}", row.key);
    }
}

#[test]
fn a_shader_without_an_entry_point_the_renderer_needs_is_refused() {
    // The split stage 5's pipelines are compiled only when a frame needs them:
    // their entry points are checked when the shader is loaded.
    let renamed = SHADER_SOURCE.replace("fn fs_resolve(", "fn fs_unused(");
    assert_ne!(renamed, *SHADER_SOURCE, "the test renames fs_resolve");
    validate_wgsl(&renamed, "raymarch.wgsl").expect("still valid WGSL");
    let err = validate_raymarch_wgsl(&renamed, "raymarch.wgsl").unwrap_err().to_string();
    assert!(err.starts_with("shader raymarch.wgsl:") && err.contains("`fs_resolve`"), "{err}");
    validate_raymarch_wgsl(&SHADER_SOURCE, SHADER_PATH).unwrap_or_else(|e| panic!("{e}"));
}

// ---------------------------------------------------------------------------
// The include resolver (src/render/shader_lib.rs) and hot reload.

fn files(list: &[(&str, &str)]) -> impl FnMut(&str) -> Result<String, shader_lib::ShaderFileError> {
    let map: HashMap<String, String> = list.iter().map(|(p, s)| ((*p).to_owned(), (*s).to_owned())).collect();
    move |path| map.get(path).cloned().ok_or(shader_lib::ShaderFileError::NotBuiltIn)
}

/// The joined text without its `// #line` comments.
fn code(joined: &shader_lib::Joined) -> Vec<&str> {
    joined.source.lines().filter(|l| !l.starts_with("// #line ")).collect()
}

#[test]
fn nested_includes_relative_to_the_including_file() {
    let load = files(&[
        ("main.wgsl", "#include \"lib/a.wgsl\"\nfn main() {}"),
        ("lib/a.wgsl", "#include \"b.wgsl\"\nfn a() {}"),
        ("lib/b.wgsl", "#include \"../top.wgsl\"\nfn b() {}"),
        ("top.wgsl", "fn top() {}"),
    ]);
    let joined = shader_lib::resolve("main.wgsl", load).unwrap();
    assert_eq!(code(&joined), ["fn top() {}", "fn b() {}", "fn a() {}", "fn main() {}"]);
    assert_eq!(joined.files, ["main.wgsl", "lib/a.wgsl", "lib/b.wgsl", "top.wgsl"]);
}

#[test]
fn each_file_is_included_once() {
    let load = files(&[
        ("main.wgsl", "#include \"a.wgsl\"\n#include \"b.wgsl\"\n#include \"a.wgsl\"\nfn main() {}"),
        ("a.wgsl", "#include \"common.wgsl\"\nfn a() {}"),
        ("b.wgsl", "#include \"common.wgsl\"\nfn b() {}"),
        ("common.wgsl", "const C: u32 = 1u;"),
    ]);
    let joined = shader_lib::resolve("main.wgsl", load).unwrap();
    assert_eq!(code(&joined), ["const C: u32 = 1u;", "fn a() {}", "fn b() {}", "fn main() {}"]);
}

#[test]
fn registry_includes_are_generated_once_and_not_files() {
    let load = files(&[("main.wgsl", "#include \"registry:uniforms\"\n#include \"registry:uniforms\"\nfn main() {}")]);
    let joined = shader_lib::resolve("main.wgsl", load).unwrap();
    assert_eq!(joined.files, ["main.wgsl"], "a generated include is not watched");
    let members = shader_lib::generated("uniforms").unwrap();
    assert!(members.contains("    steps: u32,") && members.contains("    density: f32,"), "{members}");
    assert_eq!(joined.source.matches("    steps: u32,").count(), 1, "joined once");
    // A naga error inside generated text maps to it, not to a shader file.
    let line = joined.source.lines().position(|l| l.starts_with("    steps: u32,")).unwrap() + 1;
    let (file, _) = shader_lib::origin(&joined.source, line).unwrap();
    assert!(file.starts_with("registry:uniforms"), "{file}");
    let err = shader_lib::resolve("main.wgsl", files(&[("main.wgsl", "\n#include \"registry:nothing\"")])).unwrap_err().to_string();
    assert!(err.starts_with("shaders/main.wgsl:2: cannot include \"registry:nothing\""), "{err}");
}

#[test]
fn a_cycle_is_an_error_naming_the_file_and_line() {
    let load = files(&[
        ("main.wgsl", "#include \"a.wgsl\""),
        ("a.wgsl", "fn a() {}\n#include \"b.wgsl\""),
        ("b.wgsl", "// b\n\n#include \"a.wgsl\""),
    ]);
    let err = shader_lib::resolve("main.wgsl", load).unwrap_err();
    assert!(matches!(&err, shader_lib::IncludeError::Cycle { file, line: 3, .. } if file == "shaders/b.wgsl"), "{err:?}");
    let text = err.to_string();
    assert!(text.starts_with("shaders/b.wgsl:3:") && text.contains("shaders/a.wgsl -> shaders/b.wgsl -> shaders/a.wgsl"), "{text}");
}

#[test]
fn a_missing_file_is_an_error_naming_the_including_file_and_line() {
    let load = files(&[("main.wgsl", "#include \"a.wgsl\""), ("a.wgsl", "fn a() {}\n\n#include \"gone.wgsl\"")]);
    let err = shader_lib::resolve("main.wgsl", load).unwrap_err().to_string();
    assert!(err.starts_with("shaders/a.wgsl:3: cannot include \"gone.wgsl\""), "{err}");
    let err = shader_lib::resolve("main.wgsl", files(&[("main.wgsl", "#include \"../up.wgsl\"")])).unwrap_err().to_string();
    assert!(err.starts_with("shaders/main.wgsl:1:"), "{err}");
    let err = shader_lib::resolve("main.wgsl", files(&[("main.wgsl", "\n#include a.wgsl")])).unwrap_err().to_string();
    assert!(err.starts_with("shaders/main.wgsl:2: malformed"), "{err}");
    let err = shader_lib::resolve("none.wgsl", files(&[])).unwrap_err().to_string();
    assert!(err.starts_with("shaders/none.wgsl: "), "{err}");
}

#[test]
fn lines_map_back_to_their_files() {
    let load = files(&[("main.wgsl", "// main\n#include \"a.wgsl\"\nfn main() {}\n"), ("a.wgsl", "// a\nfn a() {}")]);
    let joined = shader_lib::resolve("main.wgsl", load).unwrap();
    let line_of = |text: &str| joined.source.lines().position(|l| l == text).unwrap() + 1;
    assert_eq!(shader_lib::origin(&joined.source, line_of("// main")), Some(("shaders/main.wgsl".to_owned(), 1)));
    assert_eq!(shader_lib::origin(&joined.source, line_of("fn a() {}")), Some(("shaders/a.wgsl".to_owned(), 2)));
    assert_eq!(shader_lib::origin(&joined.source, line_of("fn main() {}")), Some(("shaders/main.wgsl".to_owned(), 3)));
    let line = line_of("fn a() {}");
    let message = format!("error: x\n  ┌─ wgsl:{line}:4\n   │ raymarch.wgsl:{line}");
    assert_eq!(shader_lib::relocate(&joined.source, &message), format!("error: x\n  ┌─ shaders/a.wgsl:2:4\n   │ raymarch.wgsl:{line}"));
    assert_eq!(shader_lib::relocate("fn f() {}", "wgsl:1:1"), "wgsl:1:1", "a plain source keeps its lines");
}

#[test]
fn the_builtin_table_holds_every_file_the_shader_includes() {
    let joined = shader_lib::resolve_builtin("raymarch.wgsl").unwrap();
    let mut included = joined.files.clone();
    included.sort();
    let mut table: Vec<String> = BUILTIN_FILES.iter().map(|(p, _)| (*p).to_owned()).collect();
    table.sort();
    assert_eq!(included, table, "BUILTIN_FILES and the includes agree");
    assert!(std::path::Path::new(SHADER_DIR).join("raymarch/prelude.wgsl").exists());
}

#[test]
fn hot_reload_watches_every_file_of_the_shader() {
    let watcher = ShaderWatcher::new(SHADER_PATH, true);
    let files: Vec<&str> = watcher.files().collect();
    assert_eq!(files.len(), BUILTIN_FILES.len(), "{files:?}");
    assert!(files.contains(&"raymarch/skipping.wgsl"), "{files:?}");
}
