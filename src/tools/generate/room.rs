//! A closed room (inward faces) with boxes scattered on its floor and a ceiling light.

use glam::Vec3;

use super::{box_shell, unit, Generated, Material, Object};

/// A 10 × 3 × 8 m room with about one box per 60 requested patches (at least 3, at most 200).
pub fn room_clutter(patches: u64, seed: u64) -> Generated {
    let (w, h, d) = (10.0f32, 3.0f32, 8.0f32);
    let p = |x, y, z| Vec3::new(x, y, z);
    let mut objects = vec![
        Object {
            name: "floor".into(),
            material: 0,
            faces: vec![vec![
                p(0.0, 0.0, 0.0),
                p(0.0, 0.0, d),
                p(w, 0.0, d),
                p(w, 0.0, 0.0),
            ]],
        },
        Object {
            name: "ceiling".into(),
            material: 0,
            faces: vec![vec![p(0.0, h, 0.0), p(w, h, 0.0), p(w, h, d), p(0.0, h, d)]],
        },
        Object {
            name: "walls".into(),
            material: 0,
            faces: vec![
                vec![
                    p(0.0, 0.0, 0.0),
                    p(w, 0.0, 0.0),
                    p(w, h, 0.0),
                    p(0.0, h, 0.0),
                ],
                vec![p(0.0, 0.0, d), p(0.0, h, d), p(w, h, d), p(w, 0.0, d)],
                vec![
                    p(0.0, 0.0, 0.0),
                    p(0.0, h, 0.0),
                    p(0.0, h, d),
                    p(0.0, 0.0, d),
                ],
                vec![p(w, 0.0, 0.0), p(w, 0.0, d), p(w, h, d), p(w, h, 0.0)],
            ],
        },
        Object {
            name: "light".into(),
            material: 2,
            faces: vec![vec![
                p(4.0, h - 0.01, 3.0),
                p(6.0, h - 0.01, 3.0),
                p(6.0, h - 0.01, 5.0),
                p(4.0, h - 0.01, 5.0),
            ]],
        },
    ];
    let boxes = (patches / 60).clamp(3, 200);
    for k in 0..boxes {
        let s = Vec3::new(
            0.3 + 0.9 * unit(seed, k, 0),
            0.2 + 1.2 * unit(seed, k, 1),
            0.3 + 0.9 * unit(seed, k, 2),
        );
        let c = Vec3::new(
            0.5 + (w - 1.0 - s.x) * unit(seed, k, 3),
            0.0,
            0.5 + (d - 1.0 - s.z) * unit(seed, k, 4),
        );
        objects.push(Object {
            name: format!("box_{k}"),
            material: 1,
            faces: box_shell(c, c + s),
        });
    }
    Generated {
        materials: vec![
            Material {
                name: "plaster",
                kd: [0.7, 0.7, 0.68],
                ke: [0.0; 3],
            },
            Material {
                name: "wood",
                kd: [0.45, 0.3, 0.2],
                ke: [0.0; 3],
            },
            Material {
                name: "lamp",
                kd: [0.0; 3],
                ke: [10.0, 9.5, 8.0],
            },
        ],
        objects,
        camera: None,
    }
}
