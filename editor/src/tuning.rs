//! Tuning: a slider for every model parameter with bounds; moving one edits the model
//! and asks for a rerun once the slider has rested (debounced).

use crate::document::Document;
use crate::ports::model_scope;
use egui::Ui;
use servoscope_engine::diagram::ParamValue;
use std::time::{Duration, Instant};

/// Fires once, `delay` after the last [`Debounce::mark`].
#[derive(Debug)]
pub struct Debounce {
    pub delay: Duration,
    pending: Option<Instant>,
}

impl Debounce {
    pub fn new(delay: Duration) -> Self {
        Debounce {
            delay,
            pending: None,
        }
    }
    /// Something changed at `now`.
    pub fn mark(&mut self, now: Instant) {
        self.pending = Some(now);
    }
    pub fn is_pending(&self) -> bool {
        self.pending.is_some()
    }
    /// True once when the last change is `delay` old.
    pub fn ready(&mut self, now: Instant) -> bool {
        match self.pending {
            Some(t) if now.duration_since(t) >= self.delay => {
                self.pending = None;
                true
            }
            _ => false,
        }
    }
}

/// Shows the sliders; returns true when a parameter moved.
pub fn ui(ui: &mut Ui, doc: &mut Document, live: &mut bool) -> bool {
    ui.checkbox(live, "rerun while tuning");
    let scope = model_scope(&doc.diagram);
    let tunable: Vec<(String, f64, (f64, f64), String)> = doc
        .diagram
        .parameters
        .iter()
        .filter_map(|(n, p)| {
            let b = p.bounds?;
            let v = match &p.value {
                ParamValue::Number(x) => *x,
                ParamValue::Text(t) => servoscope_engine::expr::eval(t, &scope).ok()?,
                _ => return None,
            };
            Some((n.clone(), v, b, p.unit.clone()))
        })
        .collect();
    if tunable.is_empty() {
        ui.label(
            "No uncertain parameter: tick 'uncertain' in the Model section to give one bounds.",
        );
        return false;
    }
    let mut moved = false;
    egui::Grid::new("tuning").num_columns(2).show(ui, |ui| {
        for (name, mut v, (lo, hi), unit) in tunable {
            let label = if unit.is_empty() {
                name.clone()
            } else {
                format!("{name} [{unit}]")
            };
            ui.label(label);
            let log = lo > 0.0 && hi / lo > 20.0;
            let r = ui.add(egui::Slider::new(&mut v, lo..=hi).logarithmic(log));
            if r.changed() {
                doc.edit_merged(&format!("tune {name}"), |d| {
                    d.parameters[&name].value = ParamValue::Number(v)
                });
                moved = true;
            }
            if r.drag_stopped() {
                doc.end_merge();
            }
            ui.end_row();
        }
    });
    moved
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn debounce_waits_for_the_last_change() {
        let mut d = Debounce::new(Duration::from_millis(200));
        let t0 = Instant::now();
        d.mark(t0);
        d.mark(t0 + Duration::from_millis(150));
        assert!(!d.ready(t0 + Duration::from_millis(300)));
        assert!(d.ready(t0 + Duration::from_millis(360)));
        assert!(!d.ready(t0 + Duration::from_millis(900)), "fires once");
    }
}
