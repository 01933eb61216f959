//! Labeling functions: every predicate, at its boundaries, against independent computations;
//! and alphabet constraints that are sound on the states the environments produce.

use actor::env::fallout::{CELLS, cell_index};
use actor::env::rgb_zone::ZONES;
use actor::env::{AnyEnv, Env, EnvKind, EnvRng, FalloutWorld, RgbZoneEnv, XyxyEnv, XyzEnv};
use actor::propsets::{PropSet, PropSetConfig};
use automaton_service::{Options, translate};
use nalgebra::{Vector2, Vector3};
use proptest::prelude::*;
use proto::Proposition;
use rand::{Rng, SeedableRng};

fn prop(name: &str, params: &[f64]) -> Proposition {
    Proposition::instance(name, params.to_vec())
}

fn rgb() -> RgbZoneEnv {
    match AnyEnv::by_kind(EnvKind::RgbZone) {
        AnyEnv::RgbZone(e) => e,
        _ => unreachable!(),
    }
}

/// Zones on a known layout: pair k has colour `colours[k]`; zone 0 at the origin.
fn layout(e: &mut RgbZoneEnv) {
    let centres = [
        Vector2::new(0.0, 0.0),
        Vector2::new(2.0, 2.0),
        Vector2::new(-2.0, 2.0),
        Vector2::new(-2.0, -2.0),
        Vector2::new(2.0, -2.0),
        Vector2::new(0.0, 2.5),
        Vector2::new(0.0, -2.5),
        Vector2::new(2.5, 0.0),
    ];
    let colours = [
        [0.1, 0.2, 0.3],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.5, 0.5, 0.5],
    ];
    e.set_layout(centres, [0, 0, 1, 1, 2, 2, 3, 3], colours);
}

#[test]
fn at_boundaries() {
    let mut e = rgb();
    layout(&mut e);
    let r = e.config().zone_radius;
    let at0 = prop("at", &[0.1, 0.2, 0.3]);
    // Exactly on the rim (an exact offset from a centre at the origin), just inside, outside.
    e.set_agent(Vector2::new(r, 0.0), 0.0);
    assert!(e.holds(&at0));
    e.set_agent(Vector2::new(0.0, -r), 1.0);
    assert!(e.holds(&at0));
    e.set_agent(Vector2::new(r - 1e-9, 0.0), 0.0);
    assert!(e.holds(&at0));
    e.set_agent(Vector2::new(r + 1e-9, 0.0), 0.0);
    assert!(!e.holds(&at0));
    // The other zone of the pair counts too.
    e.set_agent(Vector2::new(2.0 - r + 1e-9, 2.0), 0.0);
    assert!(e.holds(&at0));
    assert!(!e.holds(&prop("at", &[1.0, 0.0, 0.0])));
    e.set_agent(Vector2::new(-2.0, 2.0 + r - 1e-9), 0.0);
    assert!(e.holds(&prop("at", &[1.0, 0.0, 0.0])));
    assert!(!e.holds(&at0));
    // A colour no zone has, wrong arity, unknown predicate: false, no panic.
    assert!(!e.holds(&prop("at", &[0.1, 0.2, 0.30001])));
    assert!(!e.holds(&prop("at", &[0.1, 0.2])));
    assert!(!e.holds(&prop("pos", &[0.1, 0.2, 0.3])));
    assert!(!e.holds(&Proposition::atom("at")));
    assert!(!e.holds(&prop("at", &[f64::NAN, 0.2, 0.3])));
}

#[test]
fn pos_boundaries() {
    let mut e = match AnyEnv::by_kind(EnvKind::Xyz) {
        AnyEnv::Xyz(e) => e,
        _ => unreachable!(),
    };
    let d = e.config().radius;
    let p = prop("pos", &[0.0, 0.0, 0.0]);
    for axis in 0..3 {
        for sign in [-1.0, 1.0] {
            let mut v = Vector3::zeros();
            v[axis] = sign * d;
            e.set_position(v);
            assert!(e.holds(&p), "on the sphere, axis {axis}");
            v[axis] = sign * (d + 1e-9);
            e.set_position(v);
            assert!(!e.holds(&p), "just outside, axis {axis}");
            v[axis] = sign * (d - 1e-9);
            e.set_position(v);
            assert!(e.holds(&p), "just inside, axis {axis}");
        }
    }
    // Off-origin centre, diagonal direction.
    let c = Vector3::new(0.5, -0.25, 0.75);
    let q = prop("pos", &[0.5, -0.25, 0.75]);
    let u = Vector3::new(1.0, 2.0, -2.0).normalize();
    e.set_position(c + u * (d - 1e-9));
    assert!(e.holds(&q));
    e.set_position(c + u * (d + 1e-9));
    assert!(!e.holds(&q));
    assert!(!e.holds(&prop("pos", &[0.5, -0.25])));
    assert!(!e.holds(&prop("xy", &[0.5, -0.25])));
}

#[test]
fn xy_boundaries_either_point() {
    let mut e = match AnyEnv::by_kind(EnvKind::Xyxy) {
        AnyEnv::Xyxy(e) => e,
        _ => unreachable!(),
    };
    let d = e.config().radius;
    let p = prop("xy", &[0.0, 0.0]);
    let far = Vector2::new(0.9, 0.9);
    for first in [true, false] {
        let place = |e: &mut XyxyEnv, v: Vector2<f64>| {
            if first {
                e.set_points(v, far)
            } else {
                e.set_points(far, v)
            }
        };
        place(&mut e, Vector2::new(d, 0.0));
        assert!(e.holds(&p));
        place(&mut e, Vector2::new(0.0, -(d + 1e-9)));
        assert!(!e.holds(&p));
        place(&mut e, Vector2::new(-(d - 1e-9), 0.0));
        assert!(e.holds(&p));
    }
    // Conjunction: one point at each of two far-apart positions.
    let q = prop("xy", &[0.9, 0.9]);
    e.set_points(Vector2::new(0.0, 0.05), far);
    assert!(e.holds(&p) && e.holds(&q));
    assert!(!e.holds(&prop("xy", &[0.0, 0.0, 0.0])));
}

#[test]
fn loc_and_rad() {
    let mut w = match AnyEnv::by_kind(EnvKind::Fallout) {
        AnyEnv::Fallout(w) => w,
        _ => unreachable!(),
    };
    let mut rad = [0.0f32; CELLS];
    rad[cell_index(3, 4)] = 0.5;
    rad[cell_index(4, 4)] = 0.5 + 1e-6;
    rad[cell_index(5, 4)] = 0.3;
    w.set_radiation(&rad);
    w.set_agent(cell_index(3, 4));
    assert!(w.holds(&prop("loc", &[3.0, 4.0])));
    assert!(!w.holds(&prop("loc", &[4.0, 3.0])));
    assert!(!w.holds(&prop("loc", &[3.5, 4.0])));
    assert!(!w.holds(&prop("loc", &[21.0, 4.0])));
    assert!(!w.holds(&prop("loc", &[-1.0, 4.0])));
    assert!(!w.holds(&prop("loc", &[3.0])));
    // rad(tol) holds strictly above tol.
    assert!(!w.holds(&prop("rad", &[0.5])));
    assert!(w.holds(&prop("rad", &[0.4999])));
    w.set_agent(cell_index(4, 4));
    assert!(w.holds(&prop("rad", &[0.5])));
    w.set_agent(cell_index(5, 4));
    assert!(!w.holds(&prop("rad", &[0.3])));
    assert!(w.holds(&prop("rad", &[0.2])));
    assert!(w.holds(&prop("rad", &[0.0])));
    assert!(!w.holds(&prop("rad", &[1.0])));
    w.set_agent(cell_index(0, 0));
    assert!(!w.holds(&prop("rad", &[0.0])));
    assert!(!w.holds(&prop("rad", &[0.2, 0.3])));
    assert!(!w.holds(&prop("at", &[0.2, 0.3, 0.1])));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn pos_matches_distance(p in prop::array::uniform3(-1.0f64..1.0),
                            c in prop::array::uniform3(-1.0f64..1.0)) {
        let mut e = XyzEnv::new(Default::default(), PropSet::build(EnvKind::Xyz, &PropSetConfig::default()));
        e.set_position(Vector3::from(p));
        let d2: f64 = p.iter().zip(&c).map(|(a, b)| (a - b) * (a - b)).sum();
        prop_assert_eq!(e.holds(&prop("pos", &c)), d2 <= 0.04);
    }

    #[test]
    fn at_matches_zones(seed in 0u64..10_000, x in -3.3f64..3.3, y in -3.3f64..3.3) {
        let mut env = AnyEnv::by_kind(EnvKind::RgbZone);
        let mut rng = EnvRng::seed_from_u64(seed);
        env.reset(&mut rng, &[]);
        let AnyEnv::RgbZone(mut e) = env else { unreachable!() };
        e.set_agent(Vector2::new(x, y), 0.0);
        for k in 0..4 {
            let colour = e.colours()[k];
            let inside = (0..ZONES).any(|z| {
                e.zone_colour(z) == colour && (e.centres()[z] - Vector2::new(x, y)).norm() <= 0.4
            });
            prop_assert_eq!(e.holds(&prop("at", &colour)), inside);
        }
    }

    #[test]
    fn loc_rad_match_grid(seed in 0u64..10_000, cell in 0usize..CELLS, tol in 0.0f64..1.0) {
        let mut env = AnyEnv::by_kind(EnvKind::Fallout);
        env.reset(&mut EnvRng::seed_from_u64(seed), &[]);
        let AnyEnv::Fallout(mut w) = env else { unreachable!() };
        w.set_agent(cell);
        let (x, y) = (cell % 21, cell / 21);
        prop_assert!(w.holds(&prop("loc", &[x as f64, y as f64])));
        prop_assert_eq!(w.holds(&prop("rad", &[tol])), w.radiation()[cell] > tol as f32);
    }
}

/// A formula mentioning every proposition of `props`, translated under `constraints`, and
/// the position in `props` of each of the automaton's atoms.
fn translate_all(
    props: &[Proposition],
    constraints: Vec<proto::Constraint>,
) -> (automaton_service::Ldba, Vec<usize>) {
    let f = props
        .iter()
        .map(|p| format!("F {p}"))
        .collect::<Vec<_>>()
        .join(" | ");
    let ldba = translate(
        &f,
        &Options {
            constraints,
            ..Options::default()
        },
    )
    .unwrap();
    let order = ldba
        .atoms
        .iter()
        .map(|a| props.iter().position(|p| p == a).unwrap())
        .collect();
    (ldba, order)
}

/// Random-walks each environment and checks that every assignment over a task's propositions
/// satisfies the environment's constraints (the automaton's `allowed`).
#[test]
fn constraints_are_sound() {
    for kind in EnvKind::ALL {
        let mut env = AnyEnv::by_kind(kind);
        let mut rng = EnvRng::seed_from_u64(kind as u64 + 7);
        let mut cur = actor::Curriculum::paper(kind, 3);
        for episode in 0..40 {
            env.reset(&mut rng, &[]);
            // Later stages have more propositions per task.
            cur.set_stage(episode % 7);
            let task = cur.sample(&mut env);
            let props = task.propositions().to_vec();
            let (ldba, order) = translate_all(&props, env.constraints(&props));
            let mut obs = vec![0.0; env.obs_shape().len()];
            env.write_obs(&mut obs);
            let width = env.action_space().width();
            let mut action = vec![0.0f32; width];
            for _ in 0..300 {
                for a in action.iter_mut() {
                    *a = match env.action_space() {
                        actor::ActionSpace::Continuous { .. } => rng.random_range(-1.0..=1.0),
                        actor::ActionSpace::Discrete { n } => rng.random_range(0..n) as f32,
                    };
                }
                env.step(&action, &mut obs);
                let truth: Vec<bool> = order.iter().map(|&i| env.holds(&props[i])).collect();
                assert!(ldba.allowed(&truth), "{kind}: {truth:?} over {props:?}");
            }
        }
    }
}

#[test]
fn constraints_shapes() {
    let e = AnyEnv::by_kind(EnvKind::Fallout);
    let c = e.constraints(&[
        prop("loc", &[1.0, 2.0]),
        prop("rad", &[0.5]),
        prop("loc", &[3.0, 2.0]),
        prop("rad", &[0.2]),
        prop("rad", &[0.35]),
    ]);
    assert_eq!(c.len(), 3, "{c:?}");
    // Close XYZ positions are not declared exclusive.
    let e = AnyEnv::by_kind(EnvKind::Xyz);
    let close = [
        prop("pos", &[0.0, 0.0, 0.0]),
        prop("pos", &[0.2, 0.0, 0.0]),
        prop("pos", &[0.9, 0.9, 0.9]),
    ];
    let c = e.constraints(&close);
    let ldba = translate(
        "F (pos(0,0,0) & pos(0.2,0,0))",
        &Options {
            constraints: c,
            ..Options::default()
        },
    )
    .unwrap();
    assert!(!ldba.is_sink(ldba.initial));
    let _ = FalloutWorld::new(
        Default::default(),
        PropSet::build(EnvKind::Fallout, &PropSetConfig::default()),
    );
}

/// FalloutWorld's map facts (`map_constraints`) are exact on the current map: every cell's
/// assignment is allowed, and wherever a `loc` holds, the allowed assignments give each `rad`
/// the value the map has in that cell.
#[test]
fn map_constraints_are_exact_on_the_map() {
    let mut rng = EnvRng::seed_from_u64(11);
    for _ in 0..20 {
        let mut env = AnyEnv::new(&actor::EnvConfig {
            map_constraints: true,
            ..actor::EnvConfig::new(EnvKind::Fallout)
        });
        env.reset(&mut rng, &[]);
        let AnyEnv::Fallout(mut w) = env else {
            unreachable!()
        };
        let cells: Vec<usize> = (0..3).map(|_| rng.random_range(0..CELLS)).collect();
        let tols = [0.2, 0.45, 0.7];
        let mut props: Vec<Proposition> = cells
            .iter()
            .map(|&c| prop("loc", &[(c % 21) as f64, (c / 21) as f64]))
            .collect();
        props.dedup();
        props.extend(tols.iter().map(|&t| prop("rad", &[t])));
        let (ldba, order) = translate_all(&props, w.constraints(&props));
        for c in 0..CELLS {
            w.set_agent(c);
            let truth: Vec<bool> = order.iter().map(|&i| w.holds(&props[i])).collect();
            assert!(ldba.allowed(&truth), "cell {c}: {truth:?} over {props:?}");
        }
        let rad = *w.radiation();
        for m in 0..1u32 << order.len() {
            let truth: Vec<bool> = (0..order.len()).map(|i| m >> i & 1 == 1).collect();
            if !ldba.allowed(&truth) {
                continue;
            }
            for (i, &pi) in order.iter().enumerate() {
                let p = &props[pi];
                if p.name != "loc" || !truth[i] {
                    continue;
                }
                let cell = cell_index(p.params[0] as usize, p.params[1] as usize);
                for (j, &pj) in order.iter().enumerate() {
                    let r = &props[pj];
                    if r.name == "rad" {
                        assert_eq!(truth[j], rad[cell] > r.params[0] as f32, "{p} {r}");
                    }
                }
            }
        }
    }
}
