//! Two-sided calibration of the error bars: of every estimator's entries, row sums and
//! radiosity on scenes known in closed form ([`support::exact`]), and of every estimator's
//! row sums on the Cornell box against an independent reference. The hemicube's bar is an
//! upper estimate on the closed forms and is tested as one.
//!
//! **What is counted** ([`support::coverage`]): a trial is a value, its reported bar `σ` and
//! its true error `e`; it misses when `|e| > 3σ`. Coverage is the share that does not miss,
//! the σ-ratio the RMS bar over the RMS error (per entry, row or patch over the seeds, then
//! averaged). Each is required in [97 %, 99.95 %] and [0.7, 1.6]. Pooled over many groups
//! both dilute one wrong group (a closed form 8 % off for one pair passed them), so every
//! group's bias, its summed error over the root of its summed variance, must also stay
//! below 4.5: unit normal for unbiased values with honest bars, so about 100 groups per
//! estimator exceed 4.5 with probability 10⁻³; measured largest 1.0 to 2.5.
//!
//! **Bounds.** Over `N` independent trials of calibrated bars the misses are binomial with
//! `p = 0.27 %`, `0.0027 N` expected. Coverage above 99.95 % means fewer than `0.0005 N`
//! misses: for `N` = 1,800 (the smallest tally here) none at all, which a calibrated bar gives
//! with probability e^-4.9 ≈ 0.7 %; for `N` = 4,800 at most two, probability 2·10⁻⁴. Below
//! 97 % means more than `0.03 N` misses, eleven times the mean, which a calibrated bar
//! practically never gives (below 10⁻³⁰). So the lower bound fails bars too narrow by a
//! factor 0.7 or more (±3 such bars are ±2.1σ: 3.6 % miss), and the upper one bars so wide
//! that nothing ever misses. Coverage cannot tell bars inflated by 1.5 from right ones (they
//! still miss now and then), so the σ-ratio carries the upper check: Student-t bars give
//! about 1.2 (the factor `T = t₁₅/3` widens the bar for its tails), and over `N` trials its
//! relative spread is about `1/√(2N)` ≈ 2 %, so bars inflated by 1.35 or more (σ-ratio 1.6)
//! fail, as do bars below 0.6 of the truth. The trials of one seed are not independent (a
//! row's entries share their sample points, every B shares the matrix), so these
//! probabilities are indicative. The seeds are fixed, so the tests are deterministic; the
//! bounds say how unlikely a pass of a wrong bar, or a failure of a right one, would be on
//! another seed set.
//!
//! **The Cornell box's row sums.** The reference is plain cosine rays from uniform points of
//! each patch (the fraction whose first hit is a patch's front, [`support::hemisphere`]),
//! which shares no sampling with the engine; its own agreement with a closed form is tested
//! first. 40,000 rays per row; its binomial variance is taken out of the squared error and
//! added to the bar for coverage ([`coverage::Tally::add_against`]). Patch size 180 (129
//! rows) keeps the passes cheap; `auto` runs at patch size 90 (418 rows × 4 seeds), where its
//! rows hold enough area-sampled pairs for their shared points to matter. The same binomial
//! bounds hold: `N` = 1,672 to 2,064 trials, 4.5 to 5.6 misses expected, none at all
//! (coverage above 99.95 %) with probability 1.1 % to 0.4 %. The σ-ratio must lie in
//! [0.9, 1.6] here: calibrated Student-t bars give about 1.2, and 0.9 is 25 % below that,
//! ten times the estimate's spread, so bars × 0.6 fail also where the bar carries a
//! conservative part (`auto`'s analytic values) that keeps its coverage above 97 %.
//! Measured at 32 samples (`cargo run --release --example calibration -- cornell` has the
//! other sample counts):
//!
//! | estimator | trials | coverage | σ-ratio | entries as independent | bar × 0.6 | bar × 1.6 |
//! |---|---|---|---|---|---|---|
//! | area (47 rows touching no other plane, 40 seeds) | 1,880 | 99.31 % | 1.22 | 94.04 %, 0.77: fails | 93.78 %: fails | 1.95: fails |
//! | solid-angle (16 seeds) | 2,064 | 99.47 % | 1.22 | 99.71 %, 1.22 (no change) | 95.59 %: fails | 1.95: fails |
//! | auto (patch size 90, 4 seeds) | 1,672 | 99.52 % | 1.29 | 97.49 %, 0.68: fails | 0.78: fails | 2.07: fails |
//! | projected (8 seeds) | 1,032 | 99.90 % | 1.40 | 100 %, 1.39 (no change) | 98.74 %: fails | 2.24: fails |
//! | hemicube, 16 points (16 seeds) | 2,064 | 99.27 % | 2.31 | (its bar is already that) | 1.39: fails | 3.70: fails |
//!
//! - `area` on the 82 rows that touch a patch of another plane: 96.0 % over 16 seeds. There
//!   the kernel's second moment is infinite, rare huge values are missed and the sums come
//!   out low by 4 to 5 bars, as on the closed forms' touching patches: not tested.
//! - `solid-angle` and `projected` rows barely correlate at this patch size: their bar from
//!   independent entries is the same, so that mutation cannot show.
//! - `projected` adds its control variate's quadrature error estimate to every bar as
//!   independent; it measures the coarser rule, so it overstates, and on the Cornell box it
//!   is about half a row's variance (and the unresolved pairs' bounds a tenth). So its row
//!   bars are an upper estimate and are tested as one: coverage at least 99.5 % (2.8 misses
//!   expected of a calibrated bar over 1,032 trials, more than 5 with probability 6 %) and
//!   σ-ratio in [1, 1.9] (its pass is the dearest here: 8 seeds).
//! - The hemicube (R = 32) is not an upper estimate on these rows: 15 of 2,064 trials miss
//!   (0.7 %), its spread over the points does not hold its discretisation error everywhere.
//!   What is tested is what holds: coverage at least 97 % and σ-ratio in [1.5, 3.5], within
//!   a factor 1.5 of the measured 2.31 (its spread over 16 seeds is a few per cent), so a
//!   change of its bar by that factor either way fails.

use radiosity::formfactor::{build_estimator, compute, EstimatorSettings, Method};
use radiosity::raytrace::Tracer;
use radiosity::scene::{self, LoadOptions, Scene};
use std::sync::OnceLock;

use crate::support::coverage::{self, Under};
use crate::support::{exact, hemisphere, howell, scene_path};

/// Asserts coverage in [97 %, 99.95 %] and σ-ratio in [0.7, 1.6] for the entries, row sums
/// and B of `under` on every closed-form scene it is valid on, at each `(samples, seeds)`.
fn assert_calibrated(under: Under, runs: &[(u32, std::ops::Range<u64>)]) {
    let scenes = exact::all();
    for (samples, seeds) in runs {
        let t = coverage::run(under, &scenes, *samples, seeds.clone());
        assert!(
            t.exact_off.is_empty(),
            "{under} at {samples}: not exact where it claims to be: {:?}",
            t.exact_off
        );
        assert!(
            t.dropped.is_empty(),
            "{under} at {samples}: pairs left out with no bar: {:?}",
            t.dropped
        );
        for (what, tally) in [("entries", &t.entries), ("rows", &t.rows), ("B", &t.b)] {
            let at = format!("{under} at {samples} samples, {what}");
            assert!(tally.trials >= 1500, "{at}: {} trials", tally.trials);
            assert!(
                (0.97..=0.9995).contains(&tally.coverage()),
                "{at}: {}",
                tally.summary()
            );
            assert!(
                (0.7..=1.6).contains(&tally.sigma_ratio()),
                "{at}: {}",
                tally.summary()
            );
            let (group, bias) = tally.largest_bias();
            assert!(bias < 4.5, "{at}: {group} biased by {bias:.1} of its bar");
        }
    }
}

#[test]
fn area_bars_are_calibrated_where_its_kernel_is_bounded() {
    // Not on touching patches (the unit box, the touching squares): there the kernel's
    // second moment is infinite and no sample spread bounds the error (tests/formfactors.rs).
    assert_calibrated(Under::Method(Method::Area), &[(32, 0..150), (256, 0..150)]);
}

/// The area estimator shares a patch's points across its row, and the side tiles' form
/// factors from the source rise and fall together as its points move, so the errors of row 0
/// and of `B₀` are correlated across the row. Their bars come from the replicates; alone,
/// over 300 seeds, row 0's σ-ratio at 32 samples and `B₀`'s at 256 must be in [0.85, 1.6].
/// Combined as independent entries they were 0.71 (the row: understated) and 1.91 (`B₀`:
/// the independent part is carried through the bounces with magnitudes added), measured.
/// One group's σ-ratio over `K` seeds has a relative spread of about `1/√(2K)` = 4 %: the
/// bounds lie 4σ or more from the 1.1 to 1.2 of calibrated bars, and from 0.71 and 1.91.
#[test]
fn bars_of_a_row_that_shares_its_points_see_the_correlation() {
    let tiles = [exact::side_tiles()];
    let area = Under::Method(Method::Area);
    let row = coverage::run(area, &tiles, 32, 0..300).rows;
    let b = coverage::run(area, &tiles, 256, 0..300).b;
    for (group, ratio) in [
        ("row 0 at 32", row.group_ratio("side tiles row 0")),
        ("B0 at 256", b.group_ratio("side tiles B0")),
    ] {
        assert!(
            ratio.is_some_and(|r| (0.85..=1.6).contains(&r)),
            "side tiles {group}: σ-ratio {ratio:?}"
        );
    }
}

#[test]
fn solid_angle_bars_are_calibrated_also_on_touching_patches() {
    assert_calibrated(
        Under::Method(Method::SolidAngle),
        &[(32, 0..100), (256, 0..100)],
    );
}

#[test]
fn projected_bars_are_calibrated_on_occluded_pairs_and_exact_elsewhere() {
    assert_calibrated(
        Under::Method(Method::Projected),
        &[(32, 0..300), (256, 0..300)],
    );
}

#[test]
fn auto_bars_are_calibrated_by_projected_and_by_area_sampling() {
    // The near and deep shadows go to projected sampling, the far one to area sampling.
    let far = exact::far_shadow();
    let tracer = Tracer::new(&far.scene).expect("embree");
    let est = build_estimator(
        Method::Auto,
        &far.scene,
        &tracer,
        &EstimatorSettings::new(32, 0),
    )
    .expect("auto");
    let (_, stats) = compute(&far.scene, est.as_ref(), &|| {});
    assert_eq!(stats.area_sampled, 2, "the far pair (0, 2), (2, 0)");
    assert_eq!(stats.unoccluded_without_rays, 2, "source and blocker");
    assert_calibrated(Under::Method(Method::Auto), &[(32, 0..300), (256, 0..300)]);
}

/// The hemicube's bar is not calibrated, and says so: it is the spread of the values at its
/// `S` stratified points, `sd/√S` (src/formfactor/hemicube/pass.rs), which treats them as
/// independent and so overstates the error of their mean. Measured here at R = 32: σ-ratio
/// 2.8 (entries), 2.7 (rows), 3.0 (B) at 16 points, 3.6, 3.2, 3.7 at 64, and 4.4 for entries
/// at 256 (R = 64); coverage 99.96 % to 100 %. So this tests what it does claim, an upper
/// estimate: coverage at least 99.5 % (a calibrated bar would be below it with probability
/// 0.3 % over these 4,800 entries, an upper estimate essentially never) and a σ-ratio from 1
/// (below, the bar would understate on average) to 5, which a bar inflated 1.4 times more
/// than now exceeds. Rows and B combine the entries' bars as independent; the overstated
/// entries cover that.
#[test]
fn hemicube_bars_are_upper_estimates_by_a_bounded_factor() {
    let scenes = exact::all();
    for (samples, seeds) in [(16, 0..100), (64, 0..40)] {
        let t = coverage::run(Under::Hemicube(32), &scenes, samples, seeds);
        assert!(t.exact_off.is_empty(), "{:?}", t.exact_off);
        assert!(t.dropped.is_empty(), "{:?}", t.dropped);
        for (what, tally) in [("entries", &t.entries), ("rows", &t.rows), ("B", &t.b)] {
            let at = format!("hemicube at {samples} points, {what}: {}", tally.summary());
            assert!(tally.trials >= 800, "{at}");
            assert!(tally.coverage() >= 0.995, "{at}");
            assert!((1.0..=5.0).contains(&tally.sigma_ratio()), "{at}");
            let (group, bias) = tally.largest_bias();
            assert!(bias < 4.5, "{at}: {group} biased by {bias:.1} of its bar");
        }
    }
}

#[test]
fn the_cosine_ray_reference_agrees_with_a_closed_form() {
    // Two opposed unit squares one apart: F = 0.19982 (Howell's catalogue), to 3σ of the
    // reference's binomial error.
    let exact = howell::parallel_rectangles(1.0, 1.0, 1.0);
    let scene = crate::support::load("parallel-squares");
    let tracer = Tracer::new(&scene).expect("embree");
    let rays = 400_000;
    let (per, _) = hemisphere::hits(&scene, &tracer, 0, rays, 3);
    let (f, se) = hemisphere::fraction(per[1], rays);
    assert!((f - exact).abs() < 3.0 * se, "{f} ± {se} vs {exact}");
}

/// The Cornell box at `patch_size` and each row's reference sum from 40,000 cosine rays,
/// computed once per patch size for every estimator's test.
fn cornell_rows(patch_size: f32) -> &'static (Scene, Vec<(usize, f64, f64)>) {
    type Rows = (Scene, Vec<(usize, f64, f64)>);
    static AT_90: OnceLock<Rows> = OnceLock::new();
    static AT_180: OnceLock<Rows> = OnceLock::new();
    let cell = if patch_size == 90.0 { &AT_90 } else { &AT_180 };
    cell.get_or_init(|| {
        let scene = scene::load(
            &scene_path("cornell-box"),
            &LoadOptions {
                patch_size: Some(patch_size),
            },
        )
        .expect("scene");
        let tracer = Tracer::new(&scene).expect("embree");
        let rows: Vec<usize> = (0..scene.patches.len()).collect();
        let reference = hemisphere::row_sums(&scene, &tracer, &rows, 40_000, 5);
        (scene, reference)
    })
}

/// The Cornell row sums of `under` at `samples` over `seeds`, at `patch_size` (90 or 180),
/// on the rows `keep` accepts.
fn cornell_row_sums(
    under: Under,
    patch_size: f32,
    samples: u32,
    seeds: std::ops::Range<u64>,
    keep: impl Fn(&Scene, usize) -> bool,
) -> coverage::Tally {
    let (scene, reference) = cornell_rows(patch_size);
    let kept: Vec<_> = reference
        .iter()
        .copied()
        .filter(|r| keep(scene, r.0))
        .collect();
    let tracer = Tracer::new(scene).expect("embree");
    coverage::run_row_sums(under, scene, &tracer, &kept, samples, seeds)
}

/// Coverage in [97 %, 99.95 %] and σ-ratio in [0.9, 1.6] of the Cornell row sums at 32
/// samples, over at least 1,500 trials.
fn assert_cornell_rows_calibrated(under: Under, t: &coverage::Tally) {
    let at = format!("{under}, Cornell row sums at 32 samples: {}", t.summary());
    assert!(t.trials >= 1500, "{at}");
    assert!((0.97..=0.9995).contains(&t.coverage()), "{at}");
    assert!((0.9..=1.6).contains(&t.sigma_ratio()), "{at}");
}

#[test]
fn cornell_row_sum_bars_of_area_sampling_are_calibrated_away_from_touching_patches() {
    let under = Under::Method(Method::Area);
    let t = cornell_row_sums(under, 180.0, 32, 0..40, |s, i| !coverage::touches(s, i));
    assert_cornell_rows_calibrated(under, &t);
}

#[test]
fn cornell_row_sum_bars_of_solid_angle_sampling_are_calibrated() {
    let under = Under::Method(Method::SolidAngle);
    let t = cornell_row_sums(under, 180.0, 32, 0..16, |_, _| true);
    assert_cornell_rows_calibrated(under, &t);
}

#[test]
fn cornell_row_sum_bars_of_auto_are_calibrated() {
    let under = Under::Method(Method::Auto);
    let t = cornell_row_sums(under, 90.0, 32, 0..4, |_, _| true);
    assert_cornell_rows_calibrated(under, &t);
}

#[test]
fn cornell_row_sum_bars_of_projected_sampling_are_upper_estimates() {
    let under = Under::Method(Method::Projected);
    let t = cornell_row_sums(under, 180.0, 32, 0..8, |_, _| true);
    let at = format!("{under}, Cornell row sums at 32 samples: {}", t.summary());
    assert!(t.trials >= 1000, "{at}");
    assert!(t.coverage() >= 0.995, "{at}");
    assert!((1.0..=1.9).contains(&t.sigma_ratio()), "{at}");
}

#[test]
fn cornell_row_sum_bars_of_the_hemicube_are_bounded() {
    let t = cornell_row_sums(Under::Hemicube(32), 180.0, 16, 0..16, |_, _| true);
    let at = format!("hemicube at 16 points, Cornell row sums: {}", t.summary());
    assert!(t.trials >= 1500, "{at}");
    assert!(t.coverage() >= 0.97, "{at}");
    assert!((1.5..=3.5).contains(&t.sigma_ratio()), "{at}");
}

/// The bake's bad-matrix warning (a row sum above 1 + 4 bars, `row_sum_violations`) on the
/// Cornell box at patch size 180 and 32 samples, `auto`. On the right matrix, over 8 seeds,
/// no row fires: each fires with probability at most `P(t₁₅ > 4.78)` = 1.2·10⁻⁴ (module doc
/// of docs/error-bars.md), 0.12 rows expected over the 1,032, none with probability 89 %.
/// Then every row whose true sum is near 1 (the reference `r` above 0.9, 45 rows) is scaled
/// alone by `(1 + 10 σ) / r` (`σ` its bar), its replicates with it (a bias of all its samples
/// that takes its expected sum 10 bars above 1; the sum's own error is about 1.2 bars, so it
/// comes out below 4 bars with probability 10⁻⁶): the warning must fire on that row and on no
/// other. (A 2 % excess, `1.02 / r`, fires on 20 and 15 of the 45 rows at seeds 0 and 1: those
/// whose bar is below about 0.5 %.)
#[test]
fn the_bad_matrix_warning_fires_on_a_biased_row_and_not_on_a_right_matrix() {
    use radiosity::formfactor::{compute_rows_keeping, Entry, FormFactorMatrix};
    use radiosity::solve::row_sum_violations;
    let (scene, reference) = cornell_rows(180.0);
    let tracer = Tracer::new(scene).expect("embree");
    let n = scene.patches.len();
    let closed: Vec<(usize, f64)> = reference
        .iter()
        .filter(|r| r.1 > 0.9)
        .map(|r| (r.0, r.1))
        .collect();
    assert!(closed.len() >= 10, "{} rows sum to about 1", closed.len());
    for seed in 0..8 {
        let est = build_estimator(
            Method::Auto,
            scene,
            &tracer,
            &EstimatorSettings::new(32, seed),
        )
        .expect("estimator");
        let m = compute_rows_keeping(scene, est.as_ref(), None, true, &|| {}).0;
        let fired = row_sum_violations(&m, 4.0);
        assert!(fired.is_empty(), "seed {seed}: {fired:?}");
        if seed > 1 {
            continue;
        }
        for &(biased, r) in &closed {
            let factor = (1.0 + 10.0 * m.row_sum_stderr(biased)) / r;
            let rows = (0..n)
                .map(|i| {
                    let (devs, _) = m.deviations(i).expect("kept");
                    let scale = if i == biased { factor as f32 } else { 1.0 };
                    m.row_entries(i)
                        .zip(devs)
                        .map(|(e, d)| {
                            let e = Entry {
                                value: e.value * scale,
                                stderr: e.stderr * scale,
                                ..e
                            };
                            let replicated = d.iter().any(|&x| x != 0.0);
                            (e, replicated.then(|| d.map(|x| x * scale)))
                        })
                        .collect()
                })
                .collect();
            let m = FormFactorMatrix::from_replicated_rows(rows, false);
            let fired: Vec<usize> = row_sum_violations(&m, 4.0).iter().map(|v| v.row).collect();
            assert_eq!(fired, [biased], "seed {seed}, row {biased} × {factor}");
        }
    }
}
