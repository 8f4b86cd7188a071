//! The tagrasp application: the operator GUI (eframe/egui) as a library so that the
//! `egui_kittest` tests can drive it.

pub mod gui;
