//! Writing a `.fmu`: the model made self-contained (subsystem files inlined) under
//! `resources/`, its description, and the generic runtime library under the platform
//! folder of the FMI version, zipped.

use crate::description::{
    instantiation_token, model_description, model_identifier, FmiVersion, Header,
};
use crate::instance::MODEL_FILE;
use crate::variables::{Role, Variables};
use servoscope_engine::diagram::Diagram;
use servoscope_engine::expr::Scope;
use servoscope_engine::load::{load_diagram, parse_diagram, to_ron};
use servoscope_engine::{Error, Model, Registry, Result};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The runtime library's file name as Cargo builds it.
pub const LIBRARY_FILE: &str = "libservoscope_fmu.so";

/// Environment variable naming the runtime library, overriding the search.
pub const LIBRARY_ENV: &str = "SERVOSCOPE_FMU_LIB";

/// An FMU before it is zipped: the model text it ships, its description and a summary.
#[derive(Clone, Debug)]
pub struct Package {
    pub version: FmiVersion,
    pub identifier: String,
    pub token: String,
    pub model_text: String,
    pub description: String,
    pub inputs: usize,
    pub outputs: usize,
    pub parameters: usize,
}

/// The runtime library: `$SERVOSCOPE_FMU_LIB`, else next to the running executable.
pub fn find_library() -> Result<PathBuf> {
    if let Some(p) = std::env::var_os(LIBRARY_ENV) {
        let p = PathBuf::from(p);
        return if p.is_file() {
            Ok(p)
        } else {
            Err(Error::Usage(format!(
                "{LIBRARY_ENV}={}: no such file (it should name {LIBRARY_FILE})",
                p.display()
            )))
        };
    }
    let exe = std::env::current_exe()
        .map_err(|e| Error::Usage(format!("cannot locate the servoscope executable: {e}")))?;
    let dir = exe.parent().unwrap_or(Path::new("."));
    // Next to the executable as installed, or in `deps/` where cargo leaves the library
    // it built as the executable's dependency.
    [dir.join(LIBRARY_FILE), dir.join("deps").join(LIBRARY_FILE)]
        .into_iter()
        .find(|p| p.is_file())
        .ok_or_else(|| {
            Error::Usage(format!(
                "the FMU runtime library {LIBRARY_FILE} is not next to {}: build it with \
                 `cargo build --release -p servoscope-fmu` (same profile as servoscope), \
                 or set {LIBRARY_ENV} to its path",
                exe.display()
            ))
        })
}

/// The description and shipped text of an FMU of `model`.
pub fn package(model: &Model, registry: &Registry, version: FmiVersion) -> Result<Package> {
    let text = self_contained_text(model)?;
    // The FMU sees exactly this text: check it the way the runtime will load it.
    let shipped = Model::from_text(&text, MODEL_FILE)?;
    let compiled = shipped.compile(registry, &Scope::new())?;
    let vars = Variables::of(&shipped, &compiled)?;
    let name = match (&shipped.diagram.name, &model.source.path) {
        (n, _) if !n.is_empty() => n.clone(),
        (_, Some(p)) => p
            .file_stem()
            .map_or("model".into(), |s| s.to_string_lossy().into()),
        _ => "model".into(),
    };
    let identifier = model_identifier(&name);
    let token = instantiation_token(version, &text);
    let description = model_description(
        version,
        &Header {
            model: &shipped,
            identifier: &identifier,
            token: &token,
        },
        &vars,
    );
    let count = |f: fn(&Role) -> bool| vars.list.iter().filter(|v| f(&v.role)).count();
    Ok(Package {
        version,
        identifier,
        token,
        model_text: text,
        description,
        inputs: count(|r| matches!(r, Role::Input(_))),
        outputs: count(|r| matches!(r, Role::Output(_))),
        parameters: count(|r| matches!(r, Role::Parameter(_))),
    })
}

/// Writes the FMU of `model` to `out` (atomically: a failed export leaves `out` as it was).
pub fn export(
    model: &Model,
    registry: &Registry,
    version: FmiVersion,
    library: &Path,
    out: &Path,
) -> Result<Package> {
    let p = package(model, registry, version)?;
    let binary = std::fs::read(library)
        .map_err(|e| Error::Load(format!("{}: cannot read: {e}", library.display())))?;
    let files = [
        ("modelDescription.xml".to_string(), p.description.as_bytes()),
        (
            format!("binaries/{}/{}.so", version.platform_folder(), p.identifier),
            &binary[..],
        ),
        (format!("resources/{MODEL_FILE}"), p.model_text.as_bytes()),
    ];
    let archive = zip_files(&files)
        .map_err(|e| Error::Usage(format!("{}: cannot write the archive: {e}", out.display())))?;
    servoscope_engine::atomic_file::atomic_write(out, &archive)?;
    Ok(p)
}

/// The model's text with subsystem files inlined; the file as written when it needed
/// no change (its comments and line numbers kept for messages).
fn self_contained_text(model: &Model) -> Result<String> {
    let mut d = model.diagram.clone();
    let dir = match model.source.path.as_deref().and_then(Path::parent) {
        Some(p) => p.to_path_buf(),
        None => PathBuf::from("."),
    };
    let inlined = inline_subsystems(&mut d, &dir, 0)?;
    let as_loaded = parse_diagram(&model.source.text, "model").ok();
    if !inlined && as_loaded.as_ref() == Some(&d) {
        Ok(model.source.text.clone())
    } else {
        to_ron(&d)
    }
}

/// Replaces every `file` subsystem by its inlined diagram (recursively, each file read
/// relative to the one that names it). Returns whether anything was inlined.
fn inline_subsystems(d: &mut Diagram, dir: &Path, depth: usize) -> Result<bool> {
    if depth > 32 {
        return Err(Error::Compile(
            "subsystems nest more than 32 deep (does a subsystem include itself?)".into(),
        ));
    }
    let mut any = false;
    for (name, def) in d.blocks.iter_mut() {
        if def.kind != "subsystem" {
            continue;
        }
        if let Some(f) = def.file.take() {
            let path = dir.join(&f);
            let mut child = load_diagram(&path)
                .map_err(|e| Error::Compile(format!("subsystem '{name}': {e}")))?;
            let child_dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
            inline_subsystems(&mut child, &child_dir, depth + 1)?;
            def.inline = Some(Box::new(child));
            any = true;
        } else if let Some(child) = def.inline.as_deref_mut() {
            any |= inline_subsystems(child, dir, depth + 1)?;
        }
    }
    Ok(any)
}

fn zip_files(files: &[(String, &[u8])]) -> zip::result::ZipResult<Vec<u8>> {
    let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .unix_permissions(0o644);
    for (name, bytes) in files {
        zip.start_file(name.as_str(), options)?;
        zip.write_all(bytes)?;
    }
    Ok(zip.finish()?.into_inner())
}
