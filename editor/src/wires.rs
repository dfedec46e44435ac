//! The canvas's wires, drawn on routes around the blocks ([`crate::routing`]).
//!
//! egui-snarl places the nodes and pins and drags new wires. Each pin it draws reports
//! where it went; its own wires are drawn transparent. This module routes every wire,
//! paints it behind the nodes, and finds the one under the pointer (wider, and the one a
//! right-click opens the menu of). A route is kept while its pins stay and no block that
//! moved touches it.

use crate::routing::{self, Pin};
use egui::emath::TSTransform;
use egui::{Color32, Painter, Pos2, Rect, Shape, Stroke};
use egui_snarl::ui::{PinInfo, PinWireInfo, SnarlPin, SnarlStyle};
use egui_snarl::{InPinId, NodeId, OutPinId};
use std::cell::RefCell;
use std::collections::HashMap;
use std::rc::Rc;

/// Width of a wire, and of the one under the pointer (in canvas units).
const WIDTH: f32 = 2.0;
const HOVERED_WIDTH: f32 = 3.5;
/// How near the pointer must be to a wire to take it (screen pixels).
const REACH: f32 = 5.0;
/// A pin's own area, where the pointer means the pin and not its wires (canvas units).
const PIN_REACH: f32 = 8.0;

/// Where the frame put the blocks and pins, as egui-snarl drew them.
#[derive(Default)]
pub struct Placement {
    blocks: HashMap<NodeId, Rect>,
    outputs: HashMap<OutPinId, (Pos2, Color32)>,
    inputs: HashMap<InPinId, Pos2>,
}

/// The placement of the frame being drawn, filled in by the viewer and its pins.
pub type Recorder = Rc<RefCell<Placement>>;

impl Placement {
    pub fn block(&mut self, node: NodeId, rect: Rect) {
        self.blocks.insert(node, rect);
    }

    /// The blocks' rectangles.
    pub fn blocks(&self) -> impl Iterator<Item = Rect> + '_ {
        self.blocks.values().copied()
    }

    fn over_block_or_pin(&self, p: Pos2) -> bool {
        self.blocks.values().any(|b| b.contains(p))
            || self.inputs.values().any(|q| q.distance(p) < PIN_REACH)
            || self
                .outputs
                .values()
                .any(|(q, _)| q.distance(p) < PIN_REACH)
    }
}

/// Which pin a [`RoutedPin`] is.
#[derive(Clone, Copy)]
pub enum PinEnd {
    In(InPinId),
    Out(OutPinId),
}

/// A pin that records where egui-snarl draws it. It gives egui-snarl a transparent wire
/// colour, except while a new wire is dragged out of it (that one egui-snarl draws).
pub struct RoutedPin {
    pub info: PinInfo,
    pub colour: Color32,
    pub end: PinEnd,
    pub recorder: Recorder,
    /// Where the held primary button was pressed (canvas coordinates).
    pub press: Option<Pos2>,
}

impl SnarlPin for RoutedPin {
    fn draw(
        self,
        snarl_style: &SnarlStyle,
        style: &egui::Style,
        rect: Rect,
        painter: &Painter,
    ) -> PinWireInfo {
        let mut wire = self.info.draw(snarl_style, style, rect, painter);
        let at = rect.center();
        let mut placement = self.recorder.borrow_mut();
        match self.end {
            PinEnd::In(id) => {
                placement.inputs.insert(id, at);
            }
            PinEnd::Out(id) => {
                placement.outputs.insert(id, (at, self.colour));
            }
        }
        if !self.press.is_some_and(|o| rect.expand(2.0).contains(o)) {
            wire.color = Color32::TRANSPARENT;
        }
        wire
    }
}

/// One routed wire.
#[derive(Clone, Debug)]
pub struct Wire {
    pub from: OutPinId,
    pub to: InPinId,
    /// The route's corners, in canvas coordinates.
    pub path: Vec<Pos2>,
    colour: Color32,
}

/// The routed wires of one graph.
#[derive(Default)]
pub struct Wires {
    /// The blocks the routes were made around.
    blocks: HashMap<NodeId, Rect>,
    wires: Vec<Wire>,
}

impl Wires {
    /// The routed wires, in canvas coordinates.
    pub fn routes(&self) -> &[Wire] {
        &self.wires
    }

    /// Routes `connections` as placed this frame. A route is kept while its pins stay
    /// and no block that moved, came or went touches it.
    pub fn update(&mut self, placement: &Placement, connections: &[(OutPinId, InPinId)]) {
        let blocks = &placement.blocks;
        let moved: Vec<Rect> = blocks
            .iter()
            .filter(|(n, r)| self.blocks.get(n) != Some(r))
            .chain(self.blocks.iter().filter(|(n, r)| blocks.get(n) != Some(r)))
            .map(|(_, r)| r.expand(routing::CLEARANCE))
            .collect();
        let mut kept: HashMap<(OutPinId, InPinId), Wire> = std::mem::take(&mut self.wires)
            .into_iter()
            .map(|w| ((w.from, w.to), w))
            .collect();
        // Every block, gathered only if some wire needs a new route.
        let mut all: Option<Vec<Rect>> = None;
        let pin = |at: Pos2, node: NodeId| Pin {
            at,
            block: blocks
                .get(&node)
                .copied()
                .unwrap_or(Rect::from_min_max(at, at)),
        };
        for &(from, to) in connections {
            let (Some(&(a, colour)), Some(&b)) =
                (placement.outputs.get(&from), placement.inputs.get(&to))
            else {
                continue;
            };
            let still = kept.remove(&(from, to)).filter(|w| {
                let touches = |m: &Rect| {
                    (w.path.windows(2)).any(|s| m.intersects(Rect::from_two_pos(s[0], s[1])))
                };
                w.path.first() == Some(&a)
                    && w.path.last() == Some(&b)
                    && !moved.iter().any(touches)
            });
            let path = match still {
                Some(w) => w.path,
                None => {
                    let all = all.get_or_insert_with(|| blocks.values().copied().collect());
                    routing::route(pin(a, from.node), pin(b, to.node), all)
                }
            };
            self.wires.push(Wire {
                from,
                to,
                path,
                colour,
            });
        }
        self.blocks.clone_from(blocks);
    }

    /// The wire under the screen point `pointer`, unless a block or pin is there.
    pub fn under(
        &self,
        pointer: Pos2,
        to_global: TSTransform,
        placement: &Placement,
    ) -> Option<&Wire> {
        let p = to_global.inverse() * pointer;
        if placement.over_block_or_pin(p) {
            return None;
        }
        let reach = REACH / to_global.scaling;
        self.wires
            .iter()
            .map(|w| (routing::distance(p, &w.path), w))
            .filter(|(d, _)| *d < reach)
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, w)| w)
    }

    /// The wires as shapes, `hovered` wider.
    pub fn shapes(&self, hovered: Option<(OutPinId, InPinId)>) -> Shape {
        let line = |w: &Wire| {
            let width = if hovered == Some((w.from, w.to)) {
                HOVERED_WIDTH
            } else {
                WIDTH
            };
            Shape::line(w.path.clone(), Stroke::new(width, w.colour))
        };
        Shape::Vec(self.wires.iter().map(line).collect())
    }
}
