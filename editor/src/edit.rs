//! Plain edits of a [`Diagram`]: add, connect, disconnect, delete, move, rename, copy and
//! paste, and the way into inline subsystems. No egui here: every function is
//! unit-testable on its own.

use indexmap::IndexMap;
use serde::{Deserialize, Serialize};
use servoscope_engine::diagram::{BlockDef, Diagram, Inport, Outport, ParamValue, Wire};
use servoscope_engine::Quantity;

/// The input end of a wire: a block input (`block.port`) or a root outport (by name).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Target {
    Input(String),
    Outport(String),
}

fn taken(d: &Diagram, n: &str) -> bool {
    d.blocks.contains_key(n) || d.inports.iter().any(|p| p.name == n)
}

/// A fresh name `STEM<N>` that no block or inport uses (`gain1`, `gain2`, ...); the
/// stem is `base` without trailing digits.
pub fn unique_name(d: &Diagram, base: &str) -> String {
    let stem = base.trim_end_matches(|c: char| c.is_ascii_digit());
    let stem = if stem.is_empty() { "block" } else { stem };
    (1..)
        .map(|i| format!("{stem}{i}"))
        .find(|n| !taken(d, n))
        .expect("some name is free")
}

/// Adds a block of `kind` at `pos` and returns its name.
pub fn add_block(d: &mut Diagram, kind: &str, pos: (f32, f32)) -> String {
    let name = unique_name(d, kind);
    d.blocks.insert(name.clone(), BlockDef::new(kind));
    d.layout.insert(name.clone(), pos);
    name
}

/// Adds an inport (a signal, 0 when no data drives it) at `pos`; returns its name.
pub fn add_inport(d: &mut Diagram, pos: (f32, f32)) -> String {
    let name = unique_name(d, "in");
    d.inports.push(Inport {
        name: name.clone(),
        quantity: Quantity::Signal,
        default: 0.0,
    });
    d.layout.insert(format!("in:{name}"), pos);
    name
}

/// Adds an outport reading `from` (empty: not wired yet) at `pos`; returns its name.
pub fn add_outport(d: &mut Diagram, pos: (f32, f32), from: &str) -> String {
    let stem = match from.replace(['.', '/'], "_") {
        s if s.is_empty() => "out".to_string(),
        s => s,
    };
    let name = (0..)
        .map(|i| match i {
            0 if !from.is_empty() => stem.clone(),
            0 => format!("{stem}1"),
            i => format!("{stem}{}", i + 1),
        })
        .find(|n| d.outports.iter().all(|o| &o.name != n))
        .expect("some name is free");
    d.outports.push(Outport {
        name: name.clone(),
        from: from.to_string(),
    });
    d.layout.insert(format!("out:{name}"), pos);
    name
}

/// Records output `from` (`block.port`) as an outport, placed right of its block, so
/// that every run plots it and the saved model keeps it; returns the outport's name
/// (an outport that already reads `from` is kept).
pub fn probe(d: &mut Diagram, from: &str) -> String {
    if let Some(o) = d.outports.iter().find(|o| o.from == from) {
        return o.name.clone();
    }
    let (x, y) = d.layout.get(block_of(from)).copied().unwrap_or_default();
    add_outport(d, (x + 200.0, y), from)
}

/// Blocks of `new` that `old` does not have, or has with other settings.
pub fn changed_blocks(old: &Diagram, new: &Diagram) -> Vec<String> {
    new.blocks
        .iter()
        .filter(|(n, b)| old.blocks.get(*n) != Some(b))
        .map(|(n, _)| n.clone())
        .collect()
}

/// Connects output `from` (`block.port` or an inport name) to `to`. An input has one
/// source: a previous wire into `to` is replaced.
pub fn connect(d: &mut Diagram, from: &str, to: &Target) {
    match to {
        Target::Outport(name) => {
            if let Some(o) = d.outports.iter_mut().find(|o| &o.name == name) {
                o.from = from.to_string();
            } else {
                d.outports.push(Outport {
                    name: name.clone(),
                    from: from.to_string(),
                });
            }
        }
        Target::Input(input) => {
            detach_input(d, input);
            match d.wires.iter_mut().find(|w| w.from == from) {
                Some(w) => w.to.push(input.clone()),
                None => d.wires.push(Wire {
                    from: from.to_string(),
                    to: vec![input.clone()],
                }),
            }
        }
    }
}

/// Removes the wire from `from` to `to`, if any.
pub fn disconnect(d: &mut Diagram, from: &str, to: &Target) {
    match to {
        Target::Outport(name) => {
            for o in d
                .outports
                .iter_mut()
                .filter(|o| &o.name == name && o.from == from)
            {
                o.from.clear();
            }
        }
        Target::Input(input) => {
            for w in d.wires.iter_mut().filter(|w| w.from == from) {
                w.to.retain(|t| t != input);
            }
            d.wires.retain(|w| !w.to.is_empty());
        }
    }
}

/// Removes every wire into `input`.
pub fn detach_input(d: &mut Diagram, input: &str) {
    for w in &mut d.wires {
        w.to.retain(|t| t != input);
    }
    d.wires.retain(|w| !w.to.is_empty());
}

/// Removes every wire out of `from` (and unhooks outports that read it).
pub fn detach_output(d: &mut Diagram, from: &str) {
    d.wires.retain(|w| w.from != from);
    for o in d.outports.iter_mut().filter(|o| o.from == from) {
        o.from.clear();
    }
}

/// The source of the wire into `input`, if any.
pub fn source_of(d: &Diagram, input: &str) -> Option<String> {
    d.wires
        .iter()
        .find(|w| w.to.iter().any(|t| t == input))
        .map(|w| w.from.clone())
}

fn block_of(endpoint: &str) -> &str {
    Diagram::split_port(endpoint).0
}

/// Deletes blocks with their wires and layout; outports that read them are unhooked.
pub fn delete_blocks(d: &mut Diagram, names: &[String]) {
    let gone = |e: &str| names.iter().any(|n| n == block_of(e) && e.contains('.'));
    for n in names {
        d.blocks.shift_remove(n);
        d.layout.shift_remove(n);
    }
    d.wires.retain(|w| !gone(&w.from));
    for w in &mut d.wires {
        w.to.retain(|t| !gone(t));
    }
    d.wires.retain(|w| !w.to.is_empty());
    for o in d.outports.iter_mut().filter(|o| gone(&o.from)) {
        o.from.clear();
    }
}

/// Moves a block (or a port node, keyed `in:NAME` / `out:NAME`) on the canvas.
pub fn move_block(d: &mut Diagram, key: &str, pos: (f32, f32)) {
    d.layout.insert(key.to_string(), pos);
}

/// Sets (or, with `None`, removes) one parameter of a block.
pub fn set_block_param(d: &mut Diagram, block: &str, param: &str, value: Option<ParamValue>) {
    if let Some(b) = d.blocks.get_mut(block) {
        match value {
            Some(v) => {
                b.params.insert(param.to_string(), v);
            }
            None => {
                b.params.shift_remove(param);
            }
        }
    }
}

/// Why block `old` cannot be renamed `new` (`None`: it can). The engine's rule: not
/// empty, no `.` or `/`, and no other block or inport of that name.
pub fn rename_error(d: &Diagram, old: &str, new: &str) -> Option<String> {
    if !d.blocks.contains_key(old) {
        return Some(format!("there is no block '{old}'"));
    }
    if new.is_empty() {
        return Some("a block name cannot be empty".into());
    }
    if new.contains(['.', '/']) || new.trim() != new {
        return Some(format!(
            "'{new}': a block name has no '.', '/' or surrounding spaces"
        ));
    }
    if new != old && d.blocks.contains_key(new) {
        return Some(format!("a block named '{new}' already exists"));
    }
    if d.inports.iter().any(|p| p.name == new) {
        return Some(format!("'{new}' is the name of an inport"));
    }
    None
}

/// Renames block `old` to `new` in place (same position in the block list), with its
/// layout and every wire and outport that reads or feeds it.
pub fn rename_block(d: &mut Diagram, old: &str, new: &str) -> Result<(), String> {
    if let Some(e) = rename_error(d, old, new) {
        return Err(e);
    }
    if old == new {
        return Ok(());
    }
    rename_key(&mut d.blocks, old, new);
    rename_key(&mut d.layout, old, new);
    let end = |e: &mut String| {
        if let (b, Some(p)) = Diagram::split_port(e) {
            if b == old {
                *e = format!("{new}.{p}");
            }
        }
    };
    for w in &mut d.wires {
        end(&mut w.from);
        w.to.iter_mut().for_each(end);
    }
    d.outports.iter_mut().for_each(|o| end(&mut o.from));
    Ok(())
}

fn rename_key<V>(map: &mut IndexMap<String, V>, old: &str, new: &str) {
    if let Some((i, _, v)) = map.shift_remove_full(old) {
        map.shift_insert(i, new.to_string(), v);
    }
}

/// The inline subsystem at `path` (block names from `d` inwards), if every step is one.
pub fn inner<'a>(d: &'a Diagram, path: &[String]) -> Option<&'a Diagram> {
    path.iter()
        .try_fold(d, |d, n| d.blocks.get(n)?.inline.as_deref())
}

/// [`inner`], for editing.
pub fn inner_mut<'a>(mut d: &'a mut Diagram, path: &[String]) -> Option<&'a mut Diagram> {
    for n in path {
        d = d.blocks.get_mut(n)?.inline.as_deref_mut()?;
    }
    Some(d)
}

/// How many leading steps of `path` lead into inline subsystems of `d`.
pub fn valid_depth(d: &Diagram, path: &[String]) -> usize {
    (0..=path.len())
        .rev()
        .find(|&k| inner(d, &path[..k]).is_some())
        .unwrap_or(0)
}

/// Blocks and the wires among them, as copied.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Clip {
    pub blocks: IndexMap<String, BlockDef>,
    pub layout: IndexMap<String, (f32, f32)>,
    /// Wires whose both ends are copied blocks.
    pub wires: Vec<Wire>,
}

impl Clip {
    pub fn is_empty(&self) -> bool {
        self.blocks.is_empty()
    }

    /// The clip as text for the system clipboard (RON).
    pub fn to_text(&self) -> Result<String, String> {
        ron::to_string(self).map_err(|e| e.to_string())
    }

    /// A clip copied as text, if `text` is one.
    pub fn from_text(text: &str) -> Option<Clip> {
        ron::from_str::<Clip>(text).ok().filter(|c| !c.is_empty())
    }
}

/// Copies the named blocks and the wires between them.
pub fn copy_blocks(d: &Diagram, names: &[String]) -> Clip {
    let inside = |e: &str| e.contains('.') && names.iter().any(|n| n == block_of(e));
    let mut clip = Clip::default();
    for n in names {
        if let Some(b) = d.blocks.get(n) {
            clip.blocks.insert(n.clone(), b.clone());
            if let Some(p) = d.layout.get(n) {
                clip.layout.insert(n.clone(), *p);
            }
        }
    }
    for w in d.wires.iter().filter(|w| inside(&w.from)) {
        let to: Vec<String> = w.to.iter().filter(|t| inside(t)).cloned().collect();
        if !to.is_empty() {
            clip.wires.push(Wire {
                from: w.from.clone(),
                to,
            });
        }
    }
    clip
}

/// Pastes a clip, renaming blocks that clash and shifting them by `offset`; returns
/// the new names.
pub fn paste(d: &mut Diagram, clip: &Clip, offset: (f32, f32)) -> Vec<String> {
    let mut renamed = IndexMap::new();
    for (old, b) in &clip.blocks {
        let new = if taken(d, old) {
            unique_name(d, old)
        } else {
            old.clone()
        };
        d.blocks.insert(new.clone(), b.clone());
        let (x, y) = clip.layout.get(old).copied().unwrap_or((0.0, 0.0));
        d.layout.insert(new.clone(), (x + offset.0, y + offset.1));
        renamed.insert(old.clone(), new);
    }
    let rename = |e: &str| {
        let (b, p) = Diagram::split_port(e);
        format!("{}.{}", renamed[b], p.unwrap_or_default())
    };
    for w in &clip.wires {
        for t in &w.to {
            connect(d, &rename(&w.from), &Target::Input(rename(t)));
        }
    }
    renamed.into_values().collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use servoscope_engine::diagram::Parameter;

    fn two_gains() -> Diagram {
        let mut d = Diagram::default();
        add_block(&mut d, "gain", (0.0, 0.0));
        add_block(&mut d, "gain", (100.0, 0.0));
        connect(&mut d, "gain1.y", &Target::Input("gain2.u".into()));
        d
    }

    #[test]
    fn add_names_blocks_uniquely() {
        let d = two_gains();
        assert_eq!(d.blocks.keys().collect::<Vec<_>>(), ["gain1", "gain2"]);
        assert_eq!(d.layout["gain2"], (100.0, 0.0));
        assert_eq!(d.wires, vec![Wire::new("gain1.y", &["gain2.u"])]);
    }

    #[test]
    fn connect_replaces_the_old_source_and_disconnect_drops_empty_wires() {
        let mut d = two_gains();
        connect(&mut d, "u", &Target::Input("gain2.u".into()));
        assert_eq!(d.wires, vec![Wire::new("u", &["gain2.u"])]);
        assert_eq!(source_of(&d, "gain2.u").as_deref(), Some("u"));
        disconnect(&mut d, "u", &Target::Input("gain2.u".into()));
        assert!(d.wires.is_empty());
        connect(&mut d, "gain2.y", &Target::Outport("y".into()));
        assert_eq!(d.outports[0].from, "gain2.y");
    }

    #[test]
    fn delete_removes_wires_and_unhooks_outports() {
        let mut d = two_gains();
        connect(&mut d, "gain1.y", &Target::Outport("y".into()));
        delete_blocks(&mut d, &["gain1".into()]);
        assert!(!d.blocks.contains_key("gain1") && !d.layout.contains_key("gain1"));
        assert!(d.wires.is_empty());
        assert_eq!(d.outports[0].from, "");
    }

    #[test]
    fn copy_paste_renames_and_keeps_inner_wires() {
        let mut d = two_gains();
        let clip = copy_blocks(&d, &["gain1".into(), "gain2".into()]);
        let new = paste(&mut d, &clip, (10.0, 20.0));
        assert_eq!(new, ["gain3", "gain4"]);
        assert_eq!(d.layout["gain4"], (110.0, 20.0));
        assert_eq!(source_of(&d, "gain4.u").as_deref(), Some("gain3.y"));
        move_block(&mut d, "gain3", (5.0, 5.0));
        assert_eq!(d.layout["gain3"], (5.0, 5.0));
    }
    #[test]
    fn rename_updates_wires_outports_and_layout_in_place() {
        let mut d = two_gains();
        add_block(&mut d, "gain", (0.0, 50.0));
        connect(&mut d, "gain1.y", &Target::Outport("y".into()));
        connect(&mut d, "u", &Target::Input("gain1.u".into()));
        rename_block(&mut d, "gain1", "pilot").unwrap();
        assert_eq!(
            d.blocks.keys().collect::<Vec<_>>(),
            ["pilot", "gain2", "gain3"]
        );
        assert_eq!(d.layout.keys().next().map(String::as_str), Some("pilot"));
        assert_eq!(source_of(&d, "gain2.u").as_deref(), Some("pilot.y"));
        assert_eq!(source_of(&d, "pilot.u").as_deref(), Some("u"));
        assert_eq!(d.outports[0].from, "pilot.y");
        assert!(
            rename_block(&mut d, "pilot", "pilot").is_ok(),
            "same name: no-op"
        );
    }

    #[test]
    fn rename_refuses_duplicates_empty_and_bad_names() {
        let mut d = two_gains();
        d.inports.push(servoscope_engine::diagram::Inport {
            name: "u".into(),
            quantity: servoscope_engine::Quantity::Signal,
            default: 0.0,
        });
        let before = d.clone();
        for (new, why) in [
            ("gain2", "already exists"),
            ("", "empty"),
            ("a.b", "'.'"),
            ("a/b", "'/'"),
            (" g", "spaces"),
            ("u", "inport"),
        ] {
            let e = rename_block(&mut d, "gain1", new).unwrap_err();
            assert!(e.contains(why), "{new:?}: {e}");
        }
        assert!(rename_block(&mut d, "nope", "x").is_err());
        assert_eq!(d, before, "refused renames change nothing");
    }

    #[test]
    fn ports_and_probes_are_added_with_fresh_names() {
        let mut d = two_gains();
        assert_eq!(add_inport(&mut d, (0.0, 0.0)), "in1");
        assert_eq!(add_inport(&mut d, (0.0, 50.0)), "in2");
        assert_eq!(d.layout["in:in2"], (0.0, 50.0));
        assert_eq!(add_outport(&mut d, (9.0, 9.0), ""), "out1");
        assert_eq!(add_outport(&mut d, (9.0, 9.0), ""), "out2");
        assert_eq!(probe(&mut d, "gain2.y"), "gain2_y");
        assert_eq!(d.layout["out:gain2_y"], (300.0, 0.0), "right of gain2");
        assert_eq!(probe(&mut d, "gain2.y"), "gain2_y", "probed once");
        let names: Vec<&str> = d.outports.iter().map(|o| o.name.as_str()).collect();
        assert_eq!(names, ["out1", "out2", "gain2_y"]);
        assert_eq!(d.outports[2].from, "gain2.y");
    }

    #[test]
    fn a_clip_survives_the_system_clipboard() {
        let d = two_gains();
        let clip = copy_blocks(&d, &["gain1".into(), "gain2".into()]);
        let back = Clip::from_text(&clip.to_text().unwrap()).unwrap();
        assert_eq!(back, clip);
        assert_eq!(Clip::from_text("some other text"), None);
    }

    #[test]
    fn changed_blocks_are_the_new_and_the_edited_ones() {
        let old = two_gains();
        let mut new = old.clone();
        set_block_param(&mut new, "gain2", "k", Some(2.0.into()));
        add_block(&mut new, "sum", (0.0, 0.0));
        new.parameters
            .insert("m".into(), Parameter::new(1.0, "kg", None, ""));
        assert_eq!(changed_blocks(&old, &new), ["gain2", "sum1"]);
        assert!(changed_blocks(&old, &old).is_empty());
    }

    #[test]
    fn paths_lead_into_inline_subsystems() {
        let mut inner_d = two_gains();
        let mut sub = BlockDef::new("subsystem");
        sub.inline = Some(Box::new(two_gains()));
        inner_d.blocks.insert("deep".into(), sub);
        let mut d = Diagram::default();
        let mut top = BlockDef::new("subsystem");
        top.inline = Some(Box::new(inner_d));
        d.blocks.insert("valve".into(), top);
        let path = ["valve".to_string(), "deep".to_string()];
        assert_eq!(inner(&d, &path).unwrap().blocks.len(), 2);
        add_block(inner_mut(&mut d, &path).unwrap(), "sum", (1.0, 2.0));
        assert!(inner(&d, &path).unwrap().blocks.contains_key("sum1"));
        assert_eq!(valid_depth(&d, &path), 2);
        let bad = ["valve".to_string(), "gain1".to_string()];
        assert!(inner(&d, &bad).is_none(), "gain1 is no subsystem");
        assert_eq!(valid_depth(&d, &bad), 1);
        assert_eq!(valid_depth(&d, &[]), 0);
    }
}
