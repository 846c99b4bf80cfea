//! Output surfaces: patches grouped into the surfaces a user reports on, with the form
//! factors merged area-weighted.
//!
//! A View3D case reports one row per radiating input surface, after its subsurfaces are
//! taken out and its `cmb` parts are merged; an OBJ scene reports one row per patch. Merging
//! patches `i ∈ I`, `j ∈ J` uses view factor algebra,
//! `A_I F_IJ = Σ_{i∈I} Σ_{j∈J} A_i F_ij`, and the error bars combine as independent:
//! `σ_IJ² = Σ (A_i σ_ij)² / A_I²` (every pair has its own random stream).

use crate::scene::vs3::{SurfaceKind, Vs3Case};
use crate::scene::Scene;

use super::FormFactorMatrix;

/// Which output surface every patch belongs to, and the surfaces' names and emissivities.
#[derive(Clone, Debug)]
pub struct SurfaceGroups {
    /// Output surface of each patch; `None` for patches that only obstruct.
    pub of_patch: Vec<Option<u32>>,
    pub names: Vec<String>,
    pub emissivity: Vec<f64>,
    /// Input surface number (1-based) of each output surface, as View3D numbers them.
    pub number: Vec<usize>,
}

impl SurfaceGroups {
    /// One output surface per patch, emissivity `1 − ρ` (mean over channels).
    pub fn per_patch(scene: &Scene) -> SurfaceGroups {
        let n = scene.patches.len();
        SurfaceGroups {
            of_patch: (0..n as u32).map(Some).collect(),
            names: scene
                .patches
                .iter()
                .map(|p| format!("{}-{}", scene.object_name(p), p.id + 1))
                .collect(),
            emissivity: scene
                .patches
                .iter()
                .map(|p| 1.0 - p.reflectance.iter().map(|&r| r as f64).sum::<f64>() / 3.0)
                .collect(),
            number: (1..=n).collect(),
        }
    }

    /// View3D's output surfaces of a `.vs3` case: radiating surfaces in input order, each
    /// `cmb` part merged into the surface it names; obstructions have none.
    pub fn view3d(case: &Vs3Case, scene: &Scene) -> SurfaceGroups {
        let mut output_of_surface = vec![None; case.surfaces.len()];
        let mut g = SurfaceGroups {
            of_patch: Vec::new(),
            names: Vec::new(),
            emissivity: Vec::new(),
            number: Vec::new(),
        };
        for (k, s) in case.surfaces.iter().enumerate() {
            if s.kind != SurfaceKind::Radiating {
                continue;
            }
            output_of_surface[k] = match s.combine {
                Some(c) => output_of_surface[c],
                None => {
                    g.names.push(s.name.clone());
                    g.emissivity.push(s.emissivity);
                    g.number.push(k + 1);
                    Some(g.names.len() as u32 - 1)
                }
            };
        }
        g.of_patch = scene
            .patches
            .iter()
            .map(|p| output_of_surface[p.object as usize])
            .collect();
        g
    }

    /// Number of output surfaces.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }
}

/// One merged entry: column, `F_IJ` and its standard error.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceEntry {
    pub j: u32,
    pub value: f64,
    pub stderr: f64,
}

/// The form factors between output surfaces, sparse by rows, with areas.
#[derive(Clone, Debug)]
pub struct SurfaceMatrix {
    pub areas: Vec<f64>,
    /// Row `I`: nonzero entries sorted by column.
    pub rows: Vec<Vec<SurfaceEntry>>,
}

impl SurfaceMatrix {
    /// Merges the patch matrix `m` of `scene` into the surfaces of `groups`.
    pub fn merge(scene: &Scene, m: &FormFactorMatrix, groups: &SurfaceGroups) -> SurfaceMatrix {
        let n = groups.len();
        let mut areas = vec![0.0; n];
        let mut members: Vec<Vec<usize>> = vec![Vec::new(); n];
        for (i, g) in groups.of_patch.iter().enumerate() {
            if let Some(g) = *g {
                areas[g as usize] += scene.patches[i].area;
                members[g as usize].push(i);
            }
        }
        // Dense scratch per row, cleared through the list of touched columns.
        let mut af = vec![0.0f64; n];
        let mut var = vec![0.0f64; n];
        let mut touched = Vec::new();
        let rows = members
            .iter()
            .zip(&areas)
            .map(|(patches, &area)| {
                for &i in patches {
                    let a = scene.patches[i].area;
                    for e in m.row_entries(i) {
                        let Some(jg) = groups.of_patch[e.j as usize] else {
                            continue;
                        };
                        let jg = jg as usize;
                        if af[jg] == 0.0 && var[jg] == 0.0 {
                            touched.push(jg);
                        }
                        af[jg] += a * e.value as f64;
                        if e.stderr.is_finite() {
                            var[jg] += (a * e.stderr as f64).powi(2);
                        }
                    }
                }
                touched.sort_unstable();
                touched.dedup();
                let row = touched
                    .drain(..)
                    .filter_map(|j| {
                        let (v, s2) = (af[j], var[j]);
                        af[j] = 0.0;
                        var[j] = 0.0;
                        (v != 0.0).then(|| SurfaceEntry {
                            j: j as u32,
                            value: v / area,
                            stderr: s2.sqrt() / area,
                        })
                    })
                    .collect();
                row
            })
            .collect();
        SurfaceMatrix { areas, rows }
    }

    pub fn n(&self) -> usize {
        self.areas.len()
    }

    /// `F_IJ` (0 where not stored).
    pub fn get(&self, i: usize, j: usize) -> f64 {
        let row = &self.rows[i];
        row.binary_search_by_key(&(j as u32), |e| e.j)
            .map_or(0.0, |k| row[k].value)
    }

    /// `Σ_J F_IJ`.
    pub fn row_sum(&self, i: usize) -> f64 {
        self.rows[i].iter().map(|e| e.value).sum()
    }
}
