//! `regseg synth`.
