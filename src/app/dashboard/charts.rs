//! Small bar charts and tables for the dashboard (egui_plot), one per count.

use std::collections::BTreeMap;

use egui::Ui;
use egui_plot::{Bar, BarChart, Plot};

/// A labelled bar chart of `counts`, with the labels under the bars and the numbers in a
/// table beside it (a chart to see, a table to read).
pub fn counts(ui: &mut Ui, id: &str, title: &str, counts: &[(String, f64)]) {
    ui.strong(title);
    ui.horizontal(|ui| {
        egui::Grid::new(format!("{id}_table"))
            .striped(true)
            .num_columns(2)
            .show(ui, |ui| {
                for (k, v) in counts {
                    ui.label(k);
                    ui.label(format_count(*v));
                    ui.end_row();
                }
            });
        let labels: Vec<String> = counts.iter().map(|(k, _)| k.clone()).collect();
        // Wide enough per bar for its label: egui_plot drops labels that would overlap.
        let width = (bar_width(ui, &labels) * counts.len() as f32).clamp(200.0, 1000.0);
        let bars: Vec<Bar> = counts
            .iter()
            .enumerate()
            .map(|(i, (k, v))| Bar::new(i as f64, *v).name(k).width(0.7))
            .collect();
        Plot::new(format!("{id}_plot"))
            .height(140.0)
            .width(width)
            .allow_drag(false)
            .allow_zoom(false)
            .allow_scroll(false)
            .show_x(false)
            // One mark per bar, so every bar has its label.
            .x_grid_spacer(egui_plot::uniform_grid_spacer(|_| [1.0, 5.0, 10.0]))
            .x_axis_formatter(move |mark, _| {
                let i = mark.value.round();
                if (mark.value - i).abs() < 1e-6 && i >= 0.0 {
                    labels.get(i as usize).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .show(ui, |plot| plot.bar_chart(BarChart::new(title, bars)));
    });
}

/// The width a bar needs for the longest of `labels` under it (at least 90 px).
fn bar_width(ui: &Ui, labels: &[String]) -> f32 {
    let font = egui::TextStyle::Body.resolve(ui.style());
    let widest = labels
        .iter()
        .map(|l| {
            ui.ctx()
                .fonts_mut(|f| f.layout_no_wrap(l.clone(), font.clone(), egui::Color32::WHITE))
                .size()
                .x
        })
        .fold(0.0f32, f32::max);
    (widest + 16.0).max(90.0)
}

fn format_count(v: f64) -> String {
    if v.fract() == 0.0 {
        format!("{}", v as i64)
    } else {
        format!("{v:.3}")
    }
}

pub fn from_map<K: ToString>(m: &BTreeMap<K, usize>) -> Vec<(String, f64)> {
    m.iter().map(|(k, v)| (k.to_string(), *v as f64)).collect()
}
