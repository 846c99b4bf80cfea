//! Default views: which of a few candidate cameras sees the scene's lit front faces, and what
//! any camera sees, so that no command draws an empty or all-back-face image without saying so.
//!
//! A view is surveyed by a [`GRID`] × [`GRID`] grid of camera rays: each first hit is on a
//! front face or a back face (black: faces are one-sided) or nothing, and a front-face hit is
//! *lit* if it is on an emitter or sees one of the brightest emitters' sample points (centroid
//! and corners pulled halfway in) unblocked. [`choose_view`] scores twelve candidates — from
//! outside the bounding box on each side along each axis (the first, from −z looking +z, is
//! the view used before), and from inside near each side (for closed rooms, which show only
//! back faces from outside; they compete only if no outside view sees front faces) — by the
//! lit fraction plus a twentieth of the front fraction, and keeps the best (the earlier
//! candidate on a tie).

use std::fmt;

use glam::Vec3;

use super::camera::{frame_bounds_along, Camera};
use crate::raytrace::Tracer;
use crate::scene::Scene;

/// Rays per side of a survey's grid.
pub const GRID: u32 = 24;

/// Most emitters a survey tests for direct light (the brightest by power).
const MAX_EMITTERS: usize = 8;

/// The front fraction an outside view needs for the inside views to be left out.
pub const MIN_OUTSIDE_FRONT: f64 = 0.05;

/// Field of view of the inside candidates, wider than the outside ones' 40°: the eye is near
/// a wall.
const INSIDE_FOV: f32 = 60.0;

/// What a grid of camera rays meets.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ViewSurvey {
    pub rays: u32,
    /// Hits on the front of a face.
    pub front: u32,
    /// Hits on the back of a face (drawn black).
    pub back: u32,
    /// Front hits that are on an emitter or see one directly.
    pub lit: u32,
}

impl ViewSurvey {
    fn fraction(&self, n: u32) -> f64 {
        f64::from(n) / f64::from(self.rays.max(1))
    }

    /// The fraction of rays that meet a front face.
    pub fn front_fraction(&self) -> f64 {
        self.fraction(self.front)
    }

    /// The fraction of rays that meet a lit front face.
    pub fn lit_fraction(&self) -> f64 {
        self.fraction(self.lit)
    }

    /// The fraction of rays that meet a back face.
    pub fn back_fraction(&self) -> f64 {
        self.fraction(self.back)
    }

    /// The candidates' ranking: lit fraction plus a twentieth of the front fraction.
    pub fn score(&self) -> f64 {
        self.lit_fraction() + 0.05 * self.front_fraction()
    }

    /// What makes the image useless, if anything: it will be black.
    pub fn problem(&self) -> Option<ViewProblem> {
        if self.front > 0 {
            None
        } else if self.back > 0 {
            Some(ViewProblem::OnlyBackFaces {
                fraction: self.back_fraction(),
            })
        } else {
            Some(ViewProblem::Nothing)
        }
    }
}

/// Why a camera's image will be black.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ViewProblem {
    /// No ray meets any face.
    Nothing,
    /// Every face the rays meet is seen from behind.
    OnlyBackFaces { fraction: f64 },
}

impl fmt::Display for ViewProblem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ViewProblem::Nothing => write!(f, "the camera sees no surface: the image will be black"),
            ViewProblem::OnlyBackFaces { fraction } => write!(
                f,
                "the camera sees only the backs of faces ({:.0}% of its view; faces are one-sided, their backs black): the image will be black",
                100.0 * fraction
            ),
        }
    }
}

/// One candidate view: from outside the bounding box or from inside near a side, looking
/// along an axis direction.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Candidate {
    pub inside: bool,
    /// Index into [`DIRECTIONS`].
    pub direction: usize,
}

/// Viewing directions with their up vectors and names, in the candidates' order.
pub const DIRECTIONS: [(Vec3, Vec3, &str); 6] = [
    (Vec3::Z, Vec3::Y, "+z"),
    (Vec3::NEG_Z, Vec3::Y, "−z"),
    (Vec3::X, Vec3::Y, "+x"),
    (Vec3::NEG_X, Vec3::Y, "−x"),
    (Vec3::NEG_Y, Vec3::Z, "−y"),
    (Vec3::Y, Vec3::Z, "+y"),
];

impl fmt::Display for Candidate {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (_, _, name) = DIRECTIONS[self.direction];
        let opposite = DIRECTIONS[self.direction ^ 1].2;
        if self.inside {
            write!(f, "from inside, near the {opposite} side, looking {name}")
        } else {
            write!(f, "from outside, on the {opposite} side, looking {name}")
        }
    }
}

/// How a command's camera was chosen (if it chose it) and what it sees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViewNote {
    pub survey: ViewSurvey,
    /// Set when the camera was chosen among candidates, not given.
    pub chosen: Option<Choice>,
}

/// The winning candidate, how many were tried and the runner-up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Choice {
    pub view: Candidate,
    pub candidates: usize,
    pub runner_up: Option<(Candidate, ViewSurvey)>,
}

impl fmt::Display for ViewNote {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = &self.survey;
        let pct = |x: f64| format!("{:.0}%", 100.0 * x);
        match &self.chosen {
            Some(c) => {
                write!(
                    f,
                    "chose the view {} ({} of a {GRID}×{GRID} grid of rays meets front faces, {} lit directly; best of {} candidate views",
                    c.view,
                    pct(s.front_fraction()),
                    pct(s.lit_fraction()),
                    c.candidates
                )?;
                if let Some((r, rs)) = &c.runner_up {
                    write!(
                        f,
                        "; next {}: {} front, {} lit",
                        r,
                        pct(rs.front_fraction()),
                        pct(rs.lit_fraction())
                    )?;
                }
                write!(f, ")")
            }
            None => write!(
                f,
                "the camera's view: {} front faces, {} lit directly, {} back faces",
                pct(s.front_fraction()),
                pct(s.lit_fraction()),
                pct(s.back_fraction())
            ),
        }
    }
}

/// Sample points of the brightest emitters, with their normals.
fn emitter_points(scene: &Scene) -> Vec<(Vec3, Vec3)> {
    let mut emitters: Vec<(f64, usize)> = scene
        .patches
        .iter()
        .enumerate()
        .filter(|(_, p)| p.is_emitter())
        .map(|(k, p)| {
            (
                p.area * p.emission.iter().map(|&e| f64::from(e)).sum::<f64>(),
                k,
            )
        })
        .collect();
    emitters.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    let mut out = Vec::new();
    for &(_, k) in emitters.iter().take(MAX_EMITTERS) {
        let p = &scene.patches[k];
        out.push((p.centroid, p.normal));
        for v in p.vertices.iter().take(4) {
            out.push((p.centroid.lerp(*v, 0.5), p.normal));
        }
    }
    out
}

/// What `camera` sees of `scene` (whose Embree scene is `tracer`).
pub fn survey(scene: &Scene, tracer: &Tracer, camera: &Camera) -> ViewSurvey {
    survey_with(scene, tracer, camera, &emitter_points(scene))
}

fn survey_with(
    scene: &Scene,
    tracer: &Tracer,
    camera: &Camera,
    lights: &[(Vec3, Vec3)],
) -> ViewSurvey {
    let basis = camera.basis();
    let mut s = ViewSurvey {
        rays: GRID * GRID,
        ..ViewSurvey::default()
    };
    for j in 0..GRID {
        for i in 0..GRID {
            let x = (i as f32 + 0.5) / GRID as f32 * camera.width as f32;
            let y = (j as f32 + 0.5) / GRID as f32 * camera.height as f32;
            let (o, d) = basis.ray(x, y);
            let Some(hit) = tracer.first_hit(scene, o, d) else {
                continue;
            };
            let p = &scene.patches[hit.patch as usize];
            if d.dot(p.normal) >= 0.0 {
                s.back += 1;
                continue;
            }
            s.front += 1;
            let lit = p.is_emitter()
                || lights.iter().any(|&(y, ny)| {
                    let to = y - hit.point;
                    to.dot(p.normal) > 0.0
                        && to.dot(ny) < 0.0
                        && !tracer.occluded(hit.point, p.normal, y, ny)
                });
            if lit {
                s.lit += 1;
            }
        }
    }
    s
}

/// The candidate cameras for `scene`, in order (see the module docs).
fn candidates(scene: &Scene, width: u32, height: u32) -> Vec<(Candidate, Camera)> {
    let (lo, hi) = scene.bounds();
    let centre = 0.5 * (lo + hi);
    let mut out = Vec::new();
    for (direction, &(forward, up, _)) in DIRECTIONS.iter().enumerate() {
        let camera = frame_bounds_along(lo, hi, forward, up, width, height);
        out.push((
            Candidate {
                inside: false,
                direction,
            },
            camera,
        ));
    }
    for (direction, &(forward, up, _)) in DIRECTIONS.iter().enumerate() {
        let half = 0.5 * (hi - lo).dot(forward.abs());
        let eye = centre - forward * (0.9 * half);
        if let Ok(camera) = Camera::new(eye, centre, up, INSIDE_FOV, width, height) {
            out.push((
                Candidate {
                    inside: true,
                    direction,
                },
                camera,
            ));
        }
    }
    out
}

/// The candidate view that sees most of the scene's lit front faces (see the module docs),
/// with a [`ViewNote`] saying which it is and why. Inside views compete only when no outside
/// view sees front faces with [`MIN_OUTSIDE_FRONT`] of its rays (a closed room), so that a
/// scene seen well from outside is shown whole.
pub fn choose_view(scene: &Scene, tracer: &Tracer, width: u32, height: u32) -> Camera {
    let lights = emitter_points(scene);
    let mut scored: Vec<(Candidate, Camera, ViewSurvey)> = candidates(scene, width, height)
        .into_iter()
        .map(|(c, cam)| {
            let s = survey_with(scene, tracer, &cam, &lights);
            (c, cam, s)
        })
        .collect();
    let outside_sees = scored
        .iter()
        .any(|(c, _, s)| !c.inside && s.front_fraction() >= MIN_OUTSIDE_FRONT);
    if outside_sees {
        scored.retain(|(c, _, _)| !c.inside);
    }
    let count = scored.len();
    // Stable: on a tie the earlier candidate stays first.
    scored.sort_by(|a, b| b.2.score().total_cmp(&a.2.score()));
    let runner_up = scored.get(1).map(|r| (r.0, r.2));
    let (view, mut camera, survey) = scored.into_iter().next().unwrap_or_else(|| {
        let (lo, hi) = scene.bounds();
        let cam = frame_bounds_along(lo, hi, Vec3::Z, Vec3::Y, width, height);
        (
            Candidate {
                inside: false,
                direction: 0,
            },
            cam,
            ViewSurvey::default(),
        )
    });
    camera.note = Some(ViewNote {
        survey,
        chosen: Some(Choice {
            view,
            candidates: count,
            runner_up,
        }),
    });
    camera
}
