//! Small bar charts and tables for the dashboard (egui_plot), one per count.

use std::collections::BTreeMap;

use egui::Ui;
use egui_plot::{Bar, BarChart, Plot};

/// A labelled bar chart of `counts`, with the labels under the bars and the numbers in a
/// table beside it (a chart to see, a table to read), its columns headed `columns`.
pub fn counts(ui: &mut Ui, id: &str, title: &str, columns: [&str; 2], counts: &[(String, f64)]) {
    ui.strong(title);
    ui.horizontal(|ui| {
        egui::Grid::new(format!("{id}_table"))
            .striped(true)
            .num_columns(2)
            .show(ui, |ui| {
                for heading in columns {
                    ui.strong(heading);
                }
                ui.end_row();
                for (k, v) in counts {
                    ui.label(k);
                    ui.label(format_count(*v));
                    ui.end_row();
                }
            });
        let labels: Vec<String> = counts.iter().map(|(k, _)| k.clone()).collect();
        // Wide enough per bar for its label: egui_plot drops labels that would overlap.
        let width = (bar_width(ui, &labels) * counts.len() as f32).clamp(200.0, 1000.0);
        let y_step = nice_step(counts.iter().map(|(_, v)| *v).fold(0.0, f64::max));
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
            // About three labelled values up the side: the default spacing can put its only
            // mark above the tallest bar and leave just the 0.
            .y_grid_spacer(egui_plot::uniform_grid_spacer(move |_| {
                [y_step, y_step * 5.0, y_step * 10.0]
            }))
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

/// The step between labelled values for bars up to `max`: 1, 2 or 5 times a power of ten,
/// the largest that is at most `max / 2.5` (so 2 to 5 steps), and at least 1 (counts).
fn nice_step(max: f64) -> f64 {
    let raw = max / 2.5;
    if !(raw.is_finite() && raw > 1.0) {
        return 1.0;
    }
    let ten = 10f64.powf(raw.log10().floor());
    [5.0, 2.0, 1.0]
        .into_iter()
        .map(|m| m * ten)
        .find(|&s| s <= raw)
        .unwrap_or(ten)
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

#[cfg(test)]
mod tests {
    use super::nice_step;

    #[test]
    fn steps_are_one_two_or_five_times_a_power_of_ten() {
        assert_eq!(nice_step(65.0), 20.0);
        assert_eq!(nice_step(44.0), 10.0);
        assert_eq!(nice_step(126.0), 50.0);
        assert_eq!(nice_step(1000.0), 200.0);
        assert_eq!(nice_step(3.0), 1.0);
        assert_eq!(nice_step(0.0), 1.0);
        assert_eq!(nice_step(f64::NAN), 1.0);
    }
}
