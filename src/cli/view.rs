//! Printing how a command's camera was chosen and what it sees, with a warning before an image
//! that will be black.

use radiosity::render::Camera;

/// How to set the camera, for the notes below.
const HOW: &str = "set the camera with --eye X,Y,Z --target X,Y,Z (input coordinates) or a camera file NAME.camera.json beside the scene";

/// Prints the camera's [`radiosity::render::ViewNote`]: the chosen view and why, and a warning
/// if the image will be black.
pub(super) fn report_camera(camera: &Camera) {
    let Some(note) = camera.note else {
        return;
    };
    if note.chosen.is_some() {
        eprintln!("camera: {note}; {HOW}");
    }
    if let Some(problem) = note.survey.problem() {
        eprintln!("warning: {problem}; {HOW}");
    }
}
