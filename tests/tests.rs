//! The integration suite: one test binary, a module per topic (links once).

mod support;

mod cli;
mod formfactors;
mod scene_input;
