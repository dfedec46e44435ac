//! ISO 1219-1 style symbols of the hydraulic blocks, drawn on the canvas and in the
//! palette. Each symbol is drawn in a unit square (x right, y down) mapped onto the
//! rectangle it is given, with the stroke's colour for lines and filled triangles.

use egui::{epaint::CubicBezierShape, vec2, Painter, Pos2, Rect, Sense, Shape, Stroke, Ui, Vec2};

/// The symbols we draw; several block kinds share one.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Symbol {
    /// Double-acting cylinder with a single rod.
    Cylinder,
    /// Pump, one flow direction; `variable` adds the adjustment arrow.
    Pump { variable: bool },
    /// Motor, one flow direction.
    Motor { variable: bool },
    /// Gas-loaded accumulator.
    Accumulator,
    /// Fixed throttle (orifice, line restriction).
    Orifice,
    /// Check valve: a ball on its seat.
    CheckValve,
    /// Pressure relief valve: envelope, offset flow arrow, spring, pilot line.
    ReliefValve,
    /// Directional valve of `positions` envelopes; `servo` marks proportional control.
    Directional { positions: u8, servo: bool },
    /// Reservoir open to the atmosphere.
    Tank,
    /// Hydraulic pressure source.
    PressureSource,
}

/// The symbol of a block kind, if it has one.
pub fn symbol(kind: &str) -> Option<Symbol> {
    Some(match kind {
        "cylinder" => Symbol::Cylinder,
        "pump" => Symbol::Pump { variable: false },
        "variable_pump" => Symbol::Pump { variable: true },
        "hydraulic_motor" => Symbol::Motor { variable: false },
        "variable_motor" => Symbol::Motor { variable: true },
        "accumulator" => Symbol::Accumulator,
        "orifice" => Symbol::Orifice,
        "check_valve" => Symbol::CheckValve,
        "relief_valve" => Symbol::ReliefValve,
        "onoff_valve" => Symbol::Directional {
            positions: 2,
            servo: false,
        },
        "directional_valve_43" | "four_way_valve" => Symbol::Directional {
            positions: 3,
            servo: false,
        },
        "servo_valve_43" => Symbol::Directional {
            positions: 3,
            servo: true,
        },
        "tank" => Symbol::Tank,
        "pressure_source" => Symbol::PressureSource,
        _ => return None,
    })
}

/// A painter for one symbol: unit-square coordinates onto `rect`.
struct Pen<'a> {
    painter: &'a Painter,
    rect: Rect,
    stroke: Stroke,
}

impl Pen<'_> {
    fn at(&self, x: f32, y: f32) -> Pos2 {
        self.rect.lerp_inside(vec2(x, y))
    }
    fn line(&self, points: &[(f32, f32)]) {
        let points = points.iter().map(|&(x, y)| self.at(x, y)).collect();
        self.painter.add(Shape::line(points, self.stroke));
    }
    fn dashed(&self, from: (f32, f32), to: (f32, f32)) {
        let points = [self.at(from.0, from.1), self.at(to.0, to.1)];
        let len = self.rect.height() * 0.08;
        self.painter
            .extend(Shape::dashed_line(&points, self.stroke, len, len));
    }
    fn frame(&self, (x0, y0): (f32, f32), (x1, y1): (f32, f32)) {
        self.line(&[(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)]);
    }
    fn filled(&self, points: &[(f32, f32)]) {
        let points = points.iter().map(|&(x, y)| self.at(x, y)).collect();
        let fill = self.stroke.color;
        self.painter
            .add(Shape::convex_polygon(points, fill, Stroke::NONE));
    }
    /// A circle of radius `r` (a fraction of the rectangle's smaller side).
    fn circle(&self, (x, y): (f32, f32), r: f32) {
        let r = r * self.rect.width().min(self.rect.height());
        self.painter.circle_stroke(self.at(x, y), r, self.stroke);
    }
    fn arrow(&self, from: (f32, f32), to: (f32, f32)) {
        let (a, b) = (self.at(from.0, from.1), self.at(to.0, to.1));
        self.painter.arrow(a, b - a, self.stroke);
    }
    fn curve(&self, points: [(f32, f32); 4]) {
        let points = points.map(|(x, y)| self.at(x, y));
        self.painter.add(CubicBezierShape::from_points_stroke(
            points,
            false,
            egui::Color32::TRANSPARENT,
            self.stroke,
        ));
    }
    /// A square rectangle of the given height centred in the unit square's width.
    fn square_sides(&self, height: f32) -> f32 {
        height * self.rect.height() / self.rect.width()
    }
}

impl Symbol {
    /// Draws the symbol in a new rectangle of `size` in `ui`, in its foreground colour.
    pub fn show(self, ui: &mut Ui, size: Vec2) {
        let (rect, _) = ui.allocate_exact_size(size, Sense::hover());
        let ink = ui.visuals().widgets.noninteractive.fg_stroke;
        self.paint(ui.painter(), rect, ink);
    }

    /// Draws the symbol into `rect` with `stroke`.
    pub fn paint(self, painter: &Painter, rect: Rect, stroke: Stroke) {
        let pen = Pen {
            painter,
            rect,
            stroke,
        };
        match self {
            Symbol::Cylinder => cylinder(&pen),
            Symbol::Pump { variable } => machine(&pen, true, variable),
            Symbol::Motor { variable } => machine(&pen, false, variable),
            Symbol::Accumulator => accumulator(&pen),
            Symbol::Orifice => orifice(&pen),
            Symbol::CheckValve => check_valve(&pen),
            Symbol::ReliefValve => relief_valve(&pen),
            Symbol::Directional { positions, servo } => directional(&pen, positions, servo),
            Symbol::Tank => tank(&pen),
            Symbol::PressureSource => pressure_source(&pen),
        }
    }
}

fn cylinder(pen: &Pen) {
    pen.frame((0.1, 0.25), (0.7, 0.65));
    pen.line(&[(0.38, 0.25), (0.38, 0.65)]); // piston
    pen.line(&[(0.38, 0.45), (0.95, 0.45)]); // rod
    pen.line(&[(0.2, 0.65), (0.2, 0.85)]); // ports A and B
    pen.line(&[(0.6, 0.65), (0.6, 0.85)]);
}

/// Pump (triangle pointing out: energy leaves as flow) or motor (pointing in).
fn machine(pen: &Pen, pump: bool, variable: bool) {
    let (cx, cy, r) = (0.5, 0.5, 0.38);
    pen.circle((cx, cy), r);
    let w = pen.square_sides(1.0) * r;
    let (top, base) = (cy - r, cy - r + 0.3);
    if pump {
        pen.filled(&[(cx, top), (cx + 0.45 * w, base), (cx - 0.45 * w, base)]);
    } else {
        pen.filled(&[
            (cx, base),
            (cx - 0.45 * w, top + 0.04),
            (cx + 0.45 * w, top + 0.04),
        ]);
    }
    pen.line(&[(cx, 0.0), (cx, top)]);
    pen.line(&[(cx, cy + r), (cx, 1.0)]);
    if variable {
        pen.arrow((cx - 1.2 * w, 0.9), (cx + 1.2 * w, 0.1));
    }
}

fn accumulator(pen: &Pen) {
    let w = pen.square_sides(0.5);
    let (x0, x1) = (0.5 - w / 2.0, 0.5 + w / 2.0);
    let h = pen.rect.height() * 0.25;
    let body = Rect::from_min_max(pen.at(x0, 0.1), pen.at(x1, 0.8));
    pen.painter
        .rect_stroke(body, h, pen.stroke, egui::StrokeKind::Middle);
    pen.line(&[(x0, 0.45), (x1, 0.45)]); // separator: gas above
    pen.line(&[(0.5, 0.8), (0.5, 1.0)]);
}

fn orifice(pen: &Pen) {
    pen.line(&[(0.5, 0.0), (0.5, 1.0)]);
    pen.curve([(0.3, 0.2), (0.45, 0.4), (0.45, 0.6), (0.3, 0.8)]);
    pen.curve([(0.7, 0.2), (0.55, 0.4), (0.55, 0.6), (0.7, 0.8)]);
}

fn check_valve(pen: &Pen) {
    pen.line(&[(0.5, 0.0), (0.5, 0.3)]);
    pen.circle((0.5, 0.42), 0.12);
    pen.line(&[(0.3, 0.35), (0.5, 0.65), (0.7, 0.35)]); // seat
    pen.line(&[(0.5, 0.65), (0.5, 1.0)]);
}

fn relief_valve(pen: &Pen) {
    let w = pen.square_sides(0.7);
    let (x0, x1) = (0.5 - w / 2.0, 0.5 + w / 2.0);
    pen.frame((x0, 0.15), (x1, 0.85));
    pen.arrow((0.45, 0.85), (0.45, 0.15)); // flow path, offset: normally closed
    pen.line(&[(0.5, 0.0), (0.5, 0.15)]);
    pen.line(&[(0.5, 0.85), (0.5, 1.0)]);
    // Spring on the right, pilot line from the inlet on the left.
    let zig: Vec<(f32, f32)> = (0..=6)
        .map(|k| {
            let x = x1 + 0.03 + 0.04 * k as f32;
            (x, if k % 2 == 0 { 0.5 } else { 0.35 })
        })
        .collect();
    pen.line(&zig);
    pen.dashed((x0 - 0.1, 0.05), (x0 - 0.1, 0.5));
    pen.line(&[(x0 - 0.1, 0.5), (x0, 0.5)]);
}

fn directional(pen: &Pen, positions: u8, servo: bool) {
    // Square envelopes side by side, as large as the rectangle allows.
    let n = positions as f32;
    let (w, h) = (pen.rect.width(), pen.rect.height());
    let px = (0.95 * w / n).min(0.6 * h);
    let side = px / w;
    let left = 0.5 - side * n / 2.0;
    let (top, bottom) = (0.5 - 0.5 * px / h, 0.5 + 0.5 * px / h);
    for k in 0..positions {
        let x = left + side * k as f32;
        pen.frame((x, top), (x + side, bottom));
    }
    let cell = |k: u8, fx: f32, fy: f32| (left + side * (k as f32 + fx), top + (bottom - top) * fy);
    let last = positions - 1;
    // Outer positions: straight and crossed flow; the middle one of three: all ports shut.
    pen.arrow(cell(0, 0.3, 1.0), cell(0, 0.3, 0.0));
    pen.arrow(cell(0, 0.7, 0.0), cell(0, 0.7, 1.0));
    if positions == 3 {
        for fx in [0.3, 0.7] {
            let (x, y) = cell(1, fx, 0.0);
            pen.line(&[(x, y), (x, y + 0.1)]);
            pen.line(&[(x - 0.04, y + 0.1), (x + 0.04, y + 0.1)]);
            let (x, y) = cell(1, fx, 1.0);
            pen.line(&[(x, y), (x, y - 0.1)]);
            pen.line(&[(x - 0.04, y - 0.1), (x + 0.04, y - 0.1)]);
        }
    }
    pen.arrow(cell(last, 0.3, 1.0), cell(last, 0.7, 0.0));
    pen.arrow(cell(last, 0.7, 1.0), cell(last, 0.3, 0.0));
    if servo {
        // Proportional (servo) valve: two lines along the envelopes.
        let (x0, x1) = (left, left + side * n);
        pen.line(&[(x0, top - 0.1), (x1, top - 0.1)]);
        pen.line(&[(x0, bottom + 0.1), (x1, bottom + 0.1)]);
    }
}

fn tank(pen: &Pen) {
    pen.line(&[(0.2, 0.45), (0.2, 0.85), (0.8, 0.85), (0.8, 0.45)]);
    pen.line(&[(0.5, 0.0), (0.5, 0.7)]);
}

fn pressure_source(pen: &Pen) {
    pen.circle((0.5, 0.5), 0.3);
    let w = pen.square_sides(0.3);
    pen.filled(&[(0.5, 0.28), (0.5 + 0.5 * w, 0.62), (0.5 - 0.5 * w, 0.62)]);
    pen.line(&[(0.5, 0.8), (0.5, 1.0)]);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Paints `s` into a layer of its own and returns how many shapes it added.
    fn shapes_of(s: Symbol) -> usize {
        let ctx = egui::Context::default();
        let mut count = 0;
        let out = ctx.run_ui(egui::RawInput::default(), |ui| {
            let layer = egui::LayerId::new(egui::Order::Foreground, egui::Id::new("symbol"));
            let painter = ui.ctx().layer_painter(layer);
            let rect = Rect::from_min_size(Pos2::ZERO, vec2(48.0, 32.0));
            s.paint(&painter, rect, Stroke::new(1.0, egui::Color32::WHITE));
            count = ui
                .ctx()
                .graphics(|g| g.get(layer).map_or(0, |l| l.next_idx().0));
        });
        out.drop_without_applying_deltas();
        count
    }

    #[test]
    fn every_hydraulic_power_and_control_block_has_a_symbol() {
        let reg = servoscope_blocks::registry();
        let hydraulic: Vec<&str> = reg
            .kinds()
            .filter(|k| k.category == "hydraulic")
            .map(|k| k.name)
            .collect();
        // Lines and volumes are connections and capacities, not components ISO draws;
        // the DDV's spool drive is drawn by the valve it moves.
        let drawn: Vec<&&str> = hydraulic
            .iter()
            .filter(|k| !matches!(**k, "line" | "volume" | "ddv_spool"))
            .collect();
        for kind in &drawn {
            assert!(symbol(kind).is_some(), "{kind} has no symbol");
        }
        assert!(drawn.len() >= 13, "{drawn:?}");
        assert_eq!(symbol("gain"), None);
    }

    #[test]
    fn symbols_draw_their_parts() {
        // Cylinder: barrel (one closed line), piston, rod, two ports.
        assert_eq!(shapes_of(Symbol::Cylinder), 5);
        // A variable pump draws one more shape (the arrow's shaft and head) than a fixed one.
        let fixed = shapes_of(Symbol::Pump { variable: false });
        assert!(shapes_of(Symbol::Pump { variable: true }) > fixed);
        // A servo valve adds its two control lines to the plain 4/3 valve.
        let plain = shapes_of(Symbol::Directional {
            positions: 3,
            servo: false,
        });
        let servo = shapes_of(Symbol::Directional {
            positions: 3,
            servo: true,
        });
        assert_eq!(servo, plain + 2);
        // Two envelopes instead of three, and no shut middle position.
        let on_off = shapes_of(Symbol::Directional {
            positions: 2,
            servo: false,
        });
        assert!(on_off < plain, "{on_off} vs {plain}");
    }
}
