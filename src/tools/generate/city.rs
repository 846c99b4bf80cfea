//! An urban-like scene: a grid of box buildings of random height on a ground plane, under a
//! large emitting sky panel.

use glam::Vec3;

use super::{box_shell, unit, Generated, Material, Object};

/// A city block with about one building per 40 requested patches (at least 4, at most 400).
pub fn city(patches: u64, seed: u64) -> Generated {
    let buildings = (patches / 40).clamp(4, 400);
    let side = (buildings as f64).sqrt().ceil() as u32;
    let pitch = 30.0f32; // metres between building centres
    let extent = side as f32 * pitch;
    let mut objects = vec![Object {
        name: "ground".into(),
        material: 0,
        faces: vec![vec![
            Vec3::new(-10.0, 0.0, -10.0),
            Vec3::new(-10.0, 0.0, extent + 10.0),
            Vec3::new(extent + 10.0, 0.0, extent + 10.0),
            Vec3::new(extent + 10.0, 0.0, -10.0),
        ]],
    }];
    let mut placed = 0;
    'grid: for gx in 0..side {
        for gz in 0..side {
            if placed == buildings {
                break 'grid;
            }
            let k = (gx * side + gz) as u64;
            let w = 12.0 + 10.0 * unit(seed, k, 0);
            let d = 12.0 + 10.0 * unit(seed, k, 1);
            let h = 8.0 + 50.0 * unit(seed, k, 2).powi(2);
            let c = Vec3::new((gx as f32 + 0.5) * pitch, 0.0, (gz as f32 + 0.5) * pitch);
            let lo = c - Vec3::new(w / 2.0, 0.0, d / 2.0);
            let hi = c + Vec3::new(w / 2.0, h, d / 2.0);
            objects.push(Object {
                name: format!("building_{gx}_{gz}"),
                material: 1,
                faces: box_shell(lo, hi),
            });
            placed += 1;
        }
    }
    // The sky: a panel high above, facing down.
    let y = 200.0;
    objects.push(Object {
        name: "sky".into(),
        material: 2,
        faces: vec![vec![
            Vec3::new(-50.0, y, -50.0),
            Vec3::new(extent + 50.0, y, -50.0),
            Vec3::new(extent + 50.0, y, extent + 50.0),
            Vec3::new(-50.0, y, extent + 50.0),
        ]],
    });
    Generated {
        materials: vec![
            Material {
                name: "asphalt",
                kd: [0.1, 0.1, 0.1],
                ke: [0.0; 3],
            },
            Material {
                name: "facade",
                kd: [0.4, 0.38, 0.35],
                ke: [0.0; 3],
            },
            Material {
                name: "sky",
                kd: [0.0; 3],
                ke: [1.0, 1.0, 1.2],
            },
        ],
        objects,
        camera: None,
    }
}
