//! What the engine says about a diagram: each block's typed ports (built by the
//! registry with the model's parameters) and whether the whole diagram compiles.

use indexmap::IndexMap;
use servoscope_engine::compile::{compile, resolve_parameters, Source};
use servoscope_engine::diagram::Diagram;
use servoscope_engine::expr::Scope;
use servoscope_engine::load::load_diagram;
use servoscope_engine::{Params, Quantity, Registry};
use std::path::{Path, PathBuf};

/// One port as the canvas shows it; `None` quantity when it could not be found out.
#[derive(Clone, Debug, PartialEq)]
pub struct PortView {
    pub name: String,
    pub quantity: Option<Quantity>,
}

/// A block's interface, or why it could not be built.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BlockPorts {
    pub inputs: Vec<PortView>,
    pub outputs: Vec<PortView>,
    pub error: Option<String>,
}

/// Interfaces of every block of a diagram.
#[derive(Clone, Debug, Default)]
pub struct Interfaces {
    pub blocks: IndexMap<String, BlockPorts>,
}

fn views(ports: &[servoscope_engine::block::Port]) -> Vec<PortView> {
    ports
        .iter()
        .map(|p| PortView {
            name: p.name.clone(),
            quantity: Some(p.quantity),
        })
        .collect()
}

/// The model parameters in SI, or none if they do not resolve.
pub fn model_scope(d: &Diagram) -> Scope {
    resolve_parameters(d, &Scope::new(), &Source::default()).unwrap_or_default()
}

impl Interfaces {
    /// Builds every block with its parameters (falling back to the kind's defaults, so
    /// a half-filled block still shows its pins). `dir` resolves subsystem files.
    pub fn of(registry: &Registry, d: &Diagram, dir: Option<&Path>) -> Self {
        Self::of_depth(registry, d, dir, 0)
    }

    fn of_depth(registry: &Registry, d: &Diagram, dir: Option<&Path>, depth: usize) -> Self {
        let scope = model_scope(d);
        let blocks = d
            .blocks
            .iter()
            .map(|(name, b)| {
                let ports = if b.kind == "subsystem" {
                    subsystem_ports(registry, b, dir, depth)
                } else {
                    kind_ports(registry, &b.kind, &b.params, &scope)
                };
                (name.clone(), ports)
            })
            .collect();
        Interfaces { blocks }
    }

    /// Quantity of an output end: `block.port` or a root inport name.
    pub fn source_quantity(&self, d: &Diagram, from: &str) -> Option<Quantity> {
        match Diagram::split_port(from) {
            (b, Some(p)) => self.port(b, p, false),
            (name, None) => d
                .inports
                .iter()
                .find(|i| i.name == name)
                .map(|i| i.quantity),
        }
    }

    /// Quantity of a block input `block.port`.
    pub fn input_quantity(&self, to: &str) -> Option<Quantity> {
        match Diagram::split_port(to) {
            (b, Some(p)) => self.port(b, p, true),
            _ => None,
        }
    }

    fn port(&self, block: &str, port: &str, input: bool) -> Option<Quantity> {
        let b = self.blocks.get(block)?;
        let list = if input { &b.inputs } else { &b.outputs };
        list.iter().find(|v| v.name == port)?.quantity
    }
}

/// Ports of a registry kind with these parameter values in `scope`.
pub fn kind_ports(
    registry: &Registry,
    kind: &str,
    values: &IndexMap<String, servoscope_engine::ParamValue>,
    scope: &Scope,
) -> BlockPorts {
    let Some(k) = registry.get(kind) else {
        return BlockPorts {
            error: Some(format!("unknown block kind '{kind}'")),
            ..Default::default()
        };
    };
    let build = |values: &IndexMap<String, _>| (k.build)(&Params::new(values, scope));
    match build(values) {
        Ok(b) => BlockPorts {
            inputs: views(&b.spec.inputs),
            outputs: views(&b.spec.outputs),
            error: None,
        },
        Err(e) => {
            let msg = match &e.param {
                Some(p) => format!("parameter '{p}': {}", e.message),
                None => e.message.clone(),
            };
            let mut ports = build(&IndexMap::new())
                .map(|b| BlockPorts {
                    inputs: views(&b.spec.inputs),
                    outputs: views(&b.spec.outputs),
                    error: None,
                })
                .unwrap_or_default();
            ports.error = Some(msg);
            ports
        }
    }
}

fn subsystem_ports(
    registry: &Registry,
    b: &servoscope_engine::BlockDef,
    dir: Option<&Path>,
    depth: usize,
) -> BlockPorts {
    let (child, child_dir): (Diagram, Option<PathBuf>) = match (&b.inline, &b.file) {
        (Some(d), _) => ((**d).clone(), dir.map(Path::to_path_buf)),
        (None, Some(f)) => {
            let path = dir.unwrap_or(Path::new(".")).join(f);
            match load_diagram(&path) {
                Ok(d) => (d, path.parent().map(Path::to_path_buf)),
                Err(e) => {
                    return BlockPorts {
                        error: Some(e.to_string()),
                        ..Default::default()
                    }
                }
            }
        }
        (None, None) => {
            return BlockPorts {
                error: Some("subsystem without file or inline model".into()),
                ..Default::default()
            }
        }
    };
    let inner = (depth < 4)
        .then(|| Interfaces::of_depth(registry, &child, child_dir.as_deref(), depth + 1));
    BlockPorts {
        inputs: child
            .inports
            .iter()
            .map(|i| PortView {
                name: i.name.clone(),
                quantity: Some(i.quantity),
            })
            .collect(),
        outputs: child
            .outports
            .iter()
            .map(|o| PortView {
                name: o.name.clone(),
                quantity: inner
                    .as_ref()
                    .and_then(|i| i.source_quantity(&child, &o.from)),
            })
            .collect(),
        error: None,
    }
}

/// Where a diagram came from, for the engine's messages: the file's own text while the
/// diagram is what is saved there (so line numbers are right), else no text (messages
/// then name the file without a line).
pub fn source(path: Option<&Path>, saved: bool) -> Source {
    let text = match (path, saved) {
        (Some(p), true) => std::fs::read_to_string(p).unwrap_or_default(),
        _ => String::new(),
    };
    Source {
        path: path.map(Path::to_path_buf),
        text,
    }
}

/// Compiles the diagram as the engine would run it; the error is one line.
pub fn check(registry: &Registry, d: &Diagram, source: &Source) -> Result<(), String> {
    compile(d, registry, source, &Scope::new())
        .map(|_| ())
        .map_err(|e| e.to_string())
}

/// The block of `d` an error message names (`block 'valve'`, or any quoted block
/// name). `d` is the subsystem at `view` of the compiled model, whose blocks the engine
/// names `view/../block`.
pub fn offending_block(message: &str, d: &Diagram, view: &[String]) -> Option<String> {
    let prefix: String = view.iter().map(|v| format!("{v}/")).collect();
    let quoted = message.split('\'').skip(1).step_by(2);
    quoted
        .filter_map(|q| q.strip_prefix(prefix.as_str()))
        .map(|q| q.split('/').next().unwrap_or(q))
        .find(|q| d.blocks.contains_key(*q))
        .map(str::to_string)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::edit::{add_block, connect, Target};

    #[test]
    fn interfaces_report_quantities_and_check_names_the_block() {
        let reg = servoscope_blocks::registry();
        let mut d = Diagram::default();
        add_block(&mut d, "pressure_source", (0.0, 0.0));
        add_block(&mut d, "mass", (0.0, 0.0));
        let ifs = Interfaces::of(&reg, &d, None);
        assert_eq!(
            ifs.source_quantity(&d, "pressure_source1.p"),
            Some(Quantity::Pressure)
        );
        assert_eq!(ifs.input_quantity("mass1.f"), Some(Quantity::Force));
        connect(&mut d, "pressure_source1.p", &Target::Outport("p".into()));
        let e = check(&reg, &d, &source(None, false)).unwrap_err();
        assert_eq!(
            offending_block(&e, &d, &[]).as_deref(),
            Some("mass1"),
            "{e}"
        );
        let view = ["sub".to_string()];
        let nested = "block 'sub/mass1': input 'f' is not connected";
        assert_eq!(offending_block(nested, &d, &view).as_deref(), Some("mass1"));
        assert_eq!(offending_block(&e, &d, &view), None, "not inside 'sub'");
    }
}
