//! Every command the keyboard (or a held key, or a pointer gesture) gives the app, in one
//! table: id, what it does, its keys and the view it works in. The key handling of every
//! view asks this table (`Command::consume`, `Command::held`) and the `?` / F1 overlay
//! lists it, so a key cannot be handled without being listed (rerun's `UICommand` is the
//! model). No other file of the app names a `Key`.

use egui::{InputState, Key, KeyboardShortcut, ModifierNames, Modifiers, RichText};

/// Where a command works.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Scope {
    Everywhere,
    Annotate,
    Review,
    /// While this list is open (it takes Escape before the view does).
    Shortcuts,
}

impl Scope {
    pub const ALL: [Scope; 4] = [
        Scope::Everywhere,
        Scope::Annotate,
        Scope::Review,
        Scope::Shortcuts,
    ];

    pub fn title(self) -> &'static str {
        match self {
            Scope::Everywhere => "Everywhere",
            Scope::Annotate => "Annotate (F2)",
            Scope::Review => "Review (F3)",
            Scope::Shortcuts => "This list",
        }
    }
}

/// What sets a command off.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Trigger {
    /// A key press, with these modifiers (extra Shift and Alt are ignored, as egui's
    /// `consume_shortcut` does: list the more specific shortcut first).
    Press(KeyboardShortcut),
    /// A key held down while something else happens (Space while dragging).
    Hold(Key),
    /// A modifier held while clicking (Alt + click).
    HoldModifier(Modifiers, &'static str),
    /// A pointer gesture, described (the wheel, a middle drag, Alt + click).
    Gesture(&'static str),
}

const fn press(key: Key) -> Trigger {
    Trigger::Press(KeyboardShortcut::new(Modifiers::NONE, key))
}

const fn ctrl(key: Key) -> Trigger {
    Trigger::Press(KeyboardShortcut::new(Modifiers::COMMAND, key))
}

const fn ctrl_shift(key: Key) -> Trigger {
    Trigger::Press(KeyboardShortcut::new(
        Modifiers::COMMAND.plus(Modifiers::SHIFT),
        key,
    ))
}

impl Trigger {
    /// How the overlay and the tooltips write it (`Ctrl+Z`, `[`, `Space + drag`).
    pub fn text(&self, is_mac: bool) -> String {
        match self {
            Trigger::Press(sc) => {
                let mut s = ModifierNames::NAMES.format(&sc.modifiers, is_mac);
                if !s.is_empty() {
                    s += "+";
                }
                s + sc.logical_key.symbol_or_name()
            }
            Trigger::Hold(key) => format!("{} + drag", key.symbol_or_name()),
            Trigger::HoldModifier(m, what) => {
                format!("{} + {what}", ModifierNames::NAMES.format(m, is_mac))
            }
            Trigger::Gesture(what) => (*what).to_string(),
        }
    }

    /// Whether a text field with the keyboard keeps the key (plain keys that type or move
    /// the cursor); function keys and shortcuts with Ctrl work while typing.
    fn yields_to_typing(&self) -> bool {
        match self {
            Trigger::Press(sc) => {
                sc.conflicts_with_text_editing() && !is_function_key(sc.logical_key)
            }
            Trigger::Hold(_) => true,
            Trigger::HoldModifier(..) | Trigger::Gesture(_) => false,
        }
    }
}

fn is_function_key(key: Key) -> bool {
    key.name()
        .strip_prefix('F')
        .is_some_and(|n| n.parse::<u8>().is_ok())
}

/// Declares the commands: the enum, `ALL` (every variant, in the overlay's order) and the
/// table's columns as `match`es, so a command cannot lack a row.
macro_rules! commands {
    ($( $(#[$doc:meta])* $id:ident = ($scope:ident, $label:literal, [$($trigger:expr),+ $(,)?]) ),+ $(,)?) => {
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        pub enum Command {
            $( $(#[$doc])* $id ),+
        }

        impl Command {
            /// Every command, in the order the overlay lists them.
            pub const ALL: &'static [Command] = &[$(Command::$id),+];

            /// What it does, as the overlay says it.
            pub fn label(self) -> &'static str {
                match self { $(Command::$id => $label),+ }
            }

            pub fn scope(self) -> Scope {
                match self { $(Command::$id => Scope::$scope),+ }
            }

            /// Its keys (or gestures); the first is the one tooltips show.
            pub fn triggers(self) -> &'static [Trigger] {
                match self {
                    $(Command::$id => {
                        const TRIGGERS: &[Trigger] = &[$($trigger),+];
                        TRIGGERS
                    }),+
                }
            }
        }
    };
}

commands! {
    ToggleShortcuts = (Everywhere, "this list", [press(Key::Questionmark), press(Key::F1)]),
    ViewAnnotate = (Everywhere, "Annotate view", [press(Key::F2)]),
    ViewReview = (Everywhere, "Review view", [press(Key::F3)]),
    ViewDashboard = (Everywhere, "Dashboard view", [press(Key::F4)]),
    Quit = (Everywhere, "close the window (drafts and preferences are kept)", [ctrl(Key::Q)]),
    NextSample = (Everywhere, "next sample in the queue", [press(Key::N)]),
    PreviousSample = (Everywhere, "previous sample in the queue", [press(Key::P)]),
    ZoomWheel = (Everywhere, "zoom about the cursor", [Trigger::Gesture("Wheel")]),
    Pan = (Everywhere, "pan", [Trigger::Gesture("Middle drag"), Trigger::Hold(Key::Space)]),

    Brush = (Annotate, "brush", [press(Key::B)]),
    Eraser = (Annotate, "eraser", [press(Key::E)]),
    Lasso = (Annotate, "lasso: drag an outline, or click vertices", [press(Key::L)]),
    FillHole = (Annotate, "fill the enclosed hole under a click", [press(Key::F)]),
    ColourFill = (Annotate, "colour fill: similar colour under a click", [press(Key::G)]),
    SuperpixelBrush = (Annotate, "superpixel brush: paint whole superpixels", [press(Key::S)]),
    SuperpixelFill = (Annotate, "superpixel fill: similar superpixels up to strong edges", [press(Key::W)]),
    ClickRegion = (Annotate, "click tool: click the region, or drag a box", [press(Key::C)]),
    NegativeClick = (Annotate, "click tool: not region (a click on a point removes it)", [Trigger::HoldModifier(Modifiers::SHIFT, "click"), Trigger::Gesture("Right-click")]),
    EditPolygon = (Annotate, "lasso's last polygon: move, add, delete vertices", [Trigger::Gesture("Drag, click, right-click")]),
    ToggleSuperpixels = (Annotate, "show or hide the superpixel outlines", [press(Key::V)]),
    SmallerBrush = (Annotate, "brush size smaller", [press(Key::OpenBracket)]),
    LargerBrush = (Annotate, "brush size larger", [press(Key::CloseBracket)]),
    EraseModifier = (Annotate, "lasso, fills and superpixel brush erase instead", [Trigger::HoldModifier(Modifiers::ALT, "click")]),
    CloseLasso = (Annotate, "close the lasso's outline", [press(Key::Enter)]),
    CancelLasso = (Annotate, "cancel the lasso's outline", [press(Key::Escape)]),
    // Redo before Undo: Ctrl+Z also matches Ctrl+Shift+Z (extra Shift is ignored).
    Redo = (Annotate, "redo one stroke", [ctrl_shift(Key::Z)]),
    Undo = (Annotate, "undo one stroke", [ctrl(Key::Z)]),
    ZoomFit = (Annotate, "fit the image", [press(Key::Num0)]),
    ZoomOne = (Annotate, "one image pixel per screen pixel", [press(Key::Num1)]),
    ToggleMask = (Annotate, "hide or show the mask", [press(Key::H)]),
    ToggleOutline = (Annotate, "hide or show the last revision's outline", [press(Key::O)]),
    TogglePlan = (Annotate, "show or hide the plan: the path to the mask, from above", [press(Key::T)]),
    Submit = (Annotate, "submit the mask for review", [ctrl(Key::Enter)]),
    Preannotate = (Annotate, "pre-annotate with the model (and the next samples)", [press(Key::M)]),
    UseProposal = (Annotate, "take the model's proposal as the mask (one undo step)", [press(Key::U)]),

    Accept = (Review, "accept the revision", [press(Key::A)]),
    SendBack = (Review, "send back (asks for a comment)", [press(Key::R)]),
    SendBackWithComment = (Review, "send back with the comment typed", [ctrl(Key::Enter)]),
    ReviewToggleMask = (Review, "hide or show the mask", [press(Key::H)]),
    ShowFill = (Review, "show the mask filled", [press(Key::Num1)]),
    ShowOutline = (Review, "show the mask's outline", [press(Key::Num2)]),
    ShowDiff = (Review, "show what changed since the last revision", [press(Key::Num3)]),
    ReviewTogglePlan = (Review, "show or hide the plan: the path to the mask, from above", [press(Key::T)]),
    Pin = (Review, "pin a spot (click), scribble (drag)", [Trigger::Gesture("Click, drag")]),
    RemoveMark = (Review, "remove the nearest pin or scribble", [Trigger::Gesture("Right-click")]),

    CloseShortcuts = (Shortcuts, "close this list", [press(Key::Escape)]),
}

impl Command {
    /// How many times the command's keys were pressed this frame (a slow frame can hold
    /// several presses of `]`: each counts); consumes them. Plain keys are left to a text
    /// field that has the keyboard (`typing`).
    pub fn presses_in(self, input: &mut InputState, typing: bool) -> usize {
        self.triggers()
            .iter()
            .map(|t| match t {
                Trigger::Press(sc) if !(typing && t.yields_to_typing()) => {
                    input.count_and_consume_key(sc.modifiers, sc.logical_key)
                }
                _ => 0,
            })
            .sum()
    }

    /// Whether one of the command's keys was pressed this frame; consumes it.
    pub fn consume_in(self, input: &mut InputState, typing: bool) -> bool {
        self.presses_in(input, typing) > 0
    }

    /// `presses_in` on the context's input, with `typing` read from it.
    pub fn presses(self, ctx: &egui::Context) -> usize {
        let typing = ctx.egui_wants_keyboard_input();
        ctx.input_mut(|i| self.presses_in(i, typing))
    }

    /// `consume_in` on the context's input, with `typing` read from it.
    pub fn consume(self, ctx: &egui::Context) -> bool {
        let typing = ctx.egui_wants_keyboard_input();
        ctx.input_mut(|i| self.consume_in(i, typing))
    }

    /// Whether one of the command's hold keys (or modifiers) is down, or was pressed this
    /// frame (a quick tap can go down and up within one slow frame).
    pub fn held(self, input: &InputState) -> bool {
        self.triggers().iter().any(|t| match t {
            Trigger::Hold(key) => input.key_down(*key) || input.key_pressed(*key),
            Trigger::HoldModifier(m, _) => input.modifiers.contains(*m),
            Trigger::Press(_) | Trigger::Gesture(_) => false,
        })
    }

    /// The keys as the overlay writes them (`? / F1`).
    pub fn keys_text(self, is_mac: bool) -> String {
        self.triggers()
            .iter()
            .map(|t| t.text(is_mac))
            .collect::<Vec<_>>()
            .join(" / ")
    }

    /// The first key, for a tooltip.
    pub fn hint(self, ctx: &egui::Context) -> String {
        self.triggers()
            .first()
            .map(|t| t.text(ctx.os().is_mac()))
            .unwrap_or_default()
    }
}

/// The overlay's rows, in order: (scope title, keys, label) for every command.
pub fn overlay_rows(is_mac: bool) -> Vec<(Scope, String, &'static str)> {
    Scope::ALL
        .iter()
        .flat_map(|&scope| {
            Command::ALL
                .iter()
                .filter(move |c| c.scope() == scope)
                .map(move |c| (scope, c.keys_text(is_mac), c.label()))
        })
        .collect()
}

/// The shortcuts overlay (? or F1): the table above, one column per view.
pub fn window(ctx: &egui::Context, open: &mut bool) {
    let is_mac = ctx.os().is_mac();
    let rows = overlay_rows(is_mac);
    egui::Window::new("Keyboard shortcuts")
        .open(open)
        .collapsible(false)
        .resizable(false)
        .anchor(egui::Align2::CENTER_CENTER, egui::Vec2::ZERO)
        .show(ctx, |ui| {
            ui.horizontal_top(|ui| {
                for scope in Scope::ALL {
                    ui.vertical(|ui| {
                        ui.heading(scope.title());
                        egui::Grid::new(("shortcuts", scope.title()))
                            .num_columns(2)
                            .striped(true)
                            .show(ui, |ui| {
                                for (_, keys, what) in rows.iter().filter(|r| r.0 == scope) {
                                    // Extend, never wrap or truncate: the window sizes to
                                    // the text even on its first frame.
                                    ui.add(
                                        egui::Label::new(RichText::new(keys).strong())
                                            .wrap_mode(egui::TextWrapMode::Extend),
                                    );
                                    ui.add(
                                        egui::Label::new(*what)
                                            .wrap_mode(egui::TextWrapMode::Extend),
                                    );
                                    ui.end_row();
                                }
                            });
                    });
                    ui.add_space(12.0);
                }
            });
        });
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    /// Two commands of one view (or one of them everywhere) must not share a key press:
    /// the first in the table would always win.
    #[test]
    fn no_key_means_two_things_in_one_view() {
        let mut seen = HashSet::new();
        for c in Command::ALL {
            let views = match c.scope() {
                Scope::Everywhere => vec![Scope::Annotate, Scope::Review],
                s => vec![s],
            };
            for t in c.triggers() {
                if let Trigger::Press(sc) = t {
                    for v in &views {
                        assert!(
                            seen.insert((sc.modifiers, sc.logical_key, *v)),
                            "{} is bound twice in {}",
                            t.text(false),
                            v.title()
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn keys_are_written_as_people_read_them() {
        assert_eq!(Command::Redo.keys_text(false), "Ctrl+Shift+Z");
        assert_eq!(Command::SmallerBrush.keys_text(false), "[");
        assert_eq!(Command::ToggleShortcuts.keys_text(false), "? / F1");
        assert_eq!(Command::Pan.keys_text(false), "Middle drag / Space + drag");
        assert_eq!(Command::ZoomFit.keys_text(false), "0");
        assert_eq!(Command::EraseModifier.keys_text(false), "Alt + click");
        assert_eq!(
            Command::NegativeClick.keys_text(false),
            "Shift + click / Right-click"
        );
    }

    #[test]
    fn plain_keys_yield_to_a_text_field_but_function_keys_and_ctrl_do_not() {
        assert!(press(Key::N).yields_to_typing());
        assert!(press(Key::Escape).yields_to_typing());
        assert!(!press(Key::F3).yields_to_typing());
        assert!(!ctrl(Key::Z).yields_to_typing());
    }

    #[test]
    fn every_command_is_listed_once_in_the_overlay() {
        let rows = overlay_rows(false);
        assert_eq!(rows.len(), Command::ALL.len());
        let listed: HashSet<_> = Command::ALL.iter().collect();
        assert_eq!(listed.len(), Command::ALL.len());
    }

    /// Every key the app reacts to comes from this table: no other file of the app crate
    /// names a key or asks egui about keys or modifiers itself, so the dispatcher
    /// (`consume`, `held`) is the only way in, and the overlay lists what it matches.
    #[test]
    fn no_key_is_handled_outside_the_table() {
        fn files(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
            for entry in std::fs::read_dir(dir).unwrap() {
                let path = entry.unwrap().path();
                if path.is_dir() {
                    files(&path, out);
                } else if path.extension().is_some_and(|e| e == "rs") {
                    out.push(path);
                }
            }
        }
        let app = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
        let mut all = Vec::new();
        files(&app, &mut all);
        assert!(all.len() > 20, "found the app's files");
        let banned = [
            "Key::",
            "consume_key",
            "consume_shortcut",
            "key_pressed",
            "key_down",
            "key_released",
            "KeyboardShortcut",
            "modifiers.",
            "Event::Key",
        ];
        for path in all.iter().filter(|p| !p.ends_with("commands.rs")) {
            let text = std::fs::read_to_string(path).unwrap();
            for (n, line) in text.lines().enumerate() {
                for b in banned {
                    assert!(
                        !line.contains(b),
                        "{}:{}: `{b}` outside the command table: {line}",
                        path.display(),
                        n + 1
                    );
                }
            }
        }
    }
}
