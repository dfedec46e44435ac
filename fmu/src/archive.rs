//! Reading an FMU: the archive, its modelDescription.xml and what it declares, checked
//! far enough to say in one line why an FMU cannot run here.

use crate::description::FmiVersion;
use servoscope_engine::{Error, Quantity, Result};
use std::io::Read;
use std::path::{Path, PathBuf};

/// One variable an FMU declares.
#[derive(Clone, Debug, PartialEq)]
pub struct FmuVariable {
    pub name: String,
    pub value_reference: u32,
    /// `input`, `output`, `parameter`, `local`, `independent`, ...
    pub causality: String,
    /// `Float64` (FMI 3) or `Real` (FMI 2), or another type name.
    pub type_name: String,
    pub unit: Option<String>,
    pub start: Option<f64>,
}

impl FmuVariable {
    pub fn is_float(&self) -> bool {
        matches!(self.type_name.as_str(), "Float64" | "Real")
    }
    /// The Servoscope quantity its unit names (no unit or "1": a plain signal).
    pub fn quantity(&self) -> Option<Quantity> {
        match self.unit.as_deref() {
            None | Some("1") | Some("") => Some(Quantity::Signal),
            Some(u) => Quantity::ALL.into_iter().find(|q| q.si_unit() == u),
        }
    }
}

/// What an FMU's modelDescription.xml says.
#[derive(Clone, Debug)]
pub struct FmuDescription {
    pub version: FmiVersion,
    pub model_name: String,
    pub identifier: String,
    /// Instantiation token (FMI 3) or guid (FMI 2).
    pub token: String,
    pub generation_tool: String,
    pub variables: Vec<FmuVariable>,
    /// `DefaultExperiment/@stepSize`, if given.
    pub step_size: Option<f64>,
}

impl FmuDescription {
    pub fn with_causality<'a>(&'a self, c: &'a str) -> impl Iterator<Item = &'a FmuVariable> {
        self.variables.iter().filter(move |v| v.causality == c)
    }
    /// The path of the Linux x86-64 binary inside the archive.
    pub fn binary_path(&self) -> String {
        format!(
            "binaries/{}/{}.so",
            self.version.platform_folder(),
            self.identifier
        )
    }
}

/// An FMU read from a file: its description and the names of its files.
#[derive(Clone, Debug)]
pub struct FmuArchive {
    pub path: PathBuf,
    pub description: FmuDescription,
    pub files: Vec<String>,
}

/// Reads and checks an FMU: a readable archive, a description of FMI 3.0 or 2.0
/// co-simulation, and a binary for this platform.
pub fn read_fmu(path: &Path) -> Result<FmuArchive> {
    let at = |m: String| Error::Load(format!("{}: {m}", path.display()));
    let file = std::fs::File::open(path).map_err(|e| at(format!("cannot read: {e}")))?;
    let mut zip = zip::ZipArchive::new(file)
        .map_err(|e| at(format!("not a readable FMU (zip archive): {e}")))?;
    let files: Vec<String> = zip.file_names().map(str::to_string).collect();
    let mut xml = String::new();
    zip.by_name("modelDescription.xml")
        .map_err(|_| at("no modelDescription.xml in the archive".into()))?
        .read_to_string(&mut xml)
        .map_err(|e| at(format!("modelDescription.xml: cannot read: {e}")))?;
    let description =
        parse_description(&xml).map_err(|m| at(format!("modelDescription.xml: {m}")))?;
    let binary = description.binary_path();
    if !files.contains(&binary) {
        return Err(at(format!(
            "no binary for this platform: the FMU has no {binary} (it has: {})",
            platform_folders(&files)
        )));
    }
    Ok(FmuArchive {
        path: path.to_path_buf(),
        description,
        files,
    })
}

fn platform_folders(files: &[String]) -> String {
    let mut dirs: Vec<&str> = files
        .iter()
        .filter_map(|f| f.strip_prefix("binaries/"))
        .filter_map(|f| f.split('/').next())
        .filter(|d| !d.is_empty())
        .collect();
    dirs.dedup();
    if dirs.is_empty() {
        "no binaries at all".into()
    } else {
        dirs.join(", ")
    }
}

/// Parses a description; errors say which element or attribute is wrong.
pub fn parse_description(xml: &str) -> std::result::Result<FmuDescription, String> {
    let doc = roxmltree::Document::parse(xml).map_err(|e| format!("not well-formed XML: {e}"))?;
    let root = doc.root_element();
    if root.tag_name().name() != "fmiModelDescription" {
        return Err(format!(
            "the root element is <{}>, expected <fmiModelDescription>",
            root.tag_name().name()
        ));
    }
    let fmi = root
        .attribute("fmiVersion")
        .ok_or("<fmiModelDescription> has no fmiVersion")?;
    let version = match fmi {
        "3.0" => FmiVersion::V3,
        v if v == "2.0" || v.starts_with("2.0.") => FmiVersion::V2,
        v => {
            return Err(format!(
                "fmiVersion \"{v}\" is not supported (FMI 3.0 and 2.0 co-simulation are)"
            ))
        }
    };
    let token_attr = match version {
        FmiVersion::V3 => "instantiationToken",
        FmiVersion::V2 => "guid",
    };
    let token = root
        .attribute(token_attr)
        .ok_or_else(|| format!("<fmiModelDescription> has no {token_attr}"))?;
    let cs = root
        .children()
        .find(|n| n.has_tag_name("CoSimulation"))
        .ok_or("no <CoSimulation> element: only co-simulation FMUs can be imported")?;
    let identifier = cs
        .attribute("modelIdentifier")
        .filter(|s| !s.is_empty())
        .ok_or("<CoSimulation> has no modelIdentifier")?;
    let vars = root
        .children()
        .find(|n| n.has_tag_name("ModelVariables"))
        .ok_or("no <ModelVariables> element")?;
    let mut variables = Vec::new();
    for v in vars.children().filter(|n| n.is_element()) {
        // FMI 3 names the type by the element; FMI 2 by its child.
        let (type_node, type_name) = match version {
            FmiVersion::V3 => (v, v.tag_name().name().to_string()),
            FmiVersion::V2 => {
                let t = v
                    .children()
                    .find(|n| n.is_element())
                    .ok_or("a <ScalarVariable> has no type element")?;
                (t, t.tag_name().name().to_string())
            }
        };
        let name = v.attribute("name").ok_or("a variable has no name")?;
        let value_reference = v
            .attribute("valueReference")
            .and_then(|s| s.parse::<u32>().ok())
            .ok_or_else(|| format!("variable '{name}' has no valid valueReference"))?;
        let is_float = matches!(type_name.as_str(), "Float64" | "Real");
        let start = match (type_node.attribute("start"), is_float) {
            (Some(s), true) => Some(
                s.split_whitespace()
                    .next()
                    .unwrap_or(s)
                    .parse::<f64>()
                    .map_err(|_| format!("variable '{name}': start \"{s}\" is not a number"))?,
            ),
            _ => None,
        };
        variables.push(FmuVariable {
            name: name.to_string(),
            value_reference,
            causality: v.attribute("causality").unwrap_or("local").to_string(),
            type_name,
            unit: type_node.attribute("unit").map(str::to_string),
            start,
        });
    }
    let step_size = root
        .children()
        .find(|n| n.has_tag_name("DefaultExperiment"))
        .and_then(|n| n.attribute("stepSize"))
        .and_then(|s| s.parse::<f64>().ok());
    Ok(FmuDescription {
        version,
        model_name: root.attribute("modelName").unwrap_or_default().to_string(),
        identifier: identifier.to_string(),
        token: token.to_string(),
        generation_tool: root
            .attribute("generationTool")
            .unwrap_or_default()
            .to_string(),
        variables,
        step_size,
    })
}
