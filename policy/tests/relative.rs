//! Relative predicates (`NetConfig::relative_predicates`): a `loc(x, y)` instance's parameter
//! embedding also reads the cell's offset from the agent, so sequence embeddings are made per
//! (context, agent cell), by the encoder, the inference cache and the learner alike.

use burn::prelude::*;
use burn::tensor::Int;
use policy::config::{Method, NetConfig, Sizes};
use policy::encode::{TaskContext, encode};
use policy::inference::InferencePolicy;
use policy::{EncodedTensors, weights};
use proto::{ActionSpace, BoolFormula, Context, ObsSpace, PredicateSpec, ReachAvoid, Sequence};

const SIDE: usize = 21;

fn predicates() -> Vec<PredicateSpec> {
    vec![
        PredicateSpec::on("loc", 2, 0.0, (SIDE - 1) as f64),
        PredicateSpec::on("rad", 1, 0.0, 1.0),
    ]
}

/// A small FalloutWorld-shaped PlatoLTL network with `loc` relative.
fn net() -> NetConfig {
    NetConfig {
        max_props: 4,
        sizes: Sizes::tiny(),
        grid_coordinates: true,
        relative_predicates: vec!["loc".into()],
        ..NetConfig::new(
            Method::Plato,
            ObsSpace::Grid {
                channels: 2,
                height: SIDE,
                width: SIDE,
            },
            ActionSpace::Discrete { n: 5 },
            predicates(),
        )
    }
}

fn seq(steps: &[(&str, &str)]) -> Sequence {
    Sequence::new(
        steps
            .iter()
            .map(|(r, a)| ReachAvoid {
                reach: BoolFormula::parse(r).unwrap(),
                avoid: BoolFormula::parse(a).unwrap(),
            })
            .collect(),
    )
}

/// An observation with the agent at `(x, y)` over a radiation field that varies by cell.
fn obs_at(x: usize, y: usize) -> Vec<f32> {
    let mut obs = vec![0f32; 2 * SIDE * SIDE];
    obs[y * SIDE + x] = 1.0;
    for (i, v) in obs[SIDE * SIDE..].iter_mut().enumerate() {
        *v = ((i * 37) % 101) as f32 / 100.0;
    }
    obs
}

/// Every cell's one-hot row gives that cell back, and its origin is where `loc` at that cell
/// normalises to: the offset of `loc(x, y)` seen from its own cell is 0.
#[test]
fn agent_cell_and_its_origin_match_the_loc_normalisation() {
    let net = net();
    let loc = &predicates()[0];
    for y in 0..SIDE {
        for x in 0..SIDE {
            let cell = net
                .agent_cell(&obs_at(x, y))
                .expect("a relative grid network");
            assert_eq!(cell as usize, y * SIDE + x);
            let [ox, oy] = net.cell_origin(cell);
            assert!(
                (ox as f64 - loc.normalise(0, x as f64)).abs() < 1e-6,
                "x {x}: {ox}"
            );
            assert!(
                (oy as f64 - loc.normalise(1, y as f64)).abs() < 1e-6,
                "y {y}: {oy}"
            );
        }
    }
    assert_eq!(net.agent_cell(&[]), None, "an empty row names no cell");
    let plain = NetConfig {
        relative_predicates: Vec::new(),
        ..net
    };
    assert_eq!(
        plain.agent_cell(&obs_at(3, 4)),
        None,
        "no relative predicate, no cell"
    );
}

/// A relative predicate's inputs are its normalised parameters and then those minus the
/// context's origin; other predicates keep their parameters alone; a tree is built per
/// context, since its leaves depend on the origin.
#[test]
fn relative_parameters_are_the_cell_then_its_offset_from_the_origin() {
    let net = net();
    let s = seq(&[
        ("loc(3,4) | loc(10,0)", "rad(0.4) | loc(7,7)"),
        ("loc(20,20)", "false"),
    ]);
    let props = s.propositions();
    let origins = [net.cell_origin(6 * 21 + 5), net.cell_origin(20 * 21)];
    let ctxs: Vec<TaskContext<'_>> = origins
        .iter()
        .map(|&o| TaskContext {
            sequence: &s,
            props: &props,
            origin: Some(o),
        })
        .collect();
    let e = encode(&net, &ctxs);
    let loc = &predicates()[0];
    assert_eq!(net.param_input_width(0), 4);
    assert_eq!(net.param_input_width(1), 1);
    let group = &e.groups[0];
    assert_eq!(
        group.nodes.len(),
        8,
        "four loc leaves in each context's trees"
    );
    assert_eq!(group.params.len(), 8 * 4);
    // The leaves of context 0 come first, in the order the trees are built (back to front).
    let cells = [(20.0, 20.0), (3.0, 4.0), (10.0, 0.0), (7.0, 7.0)];
    for (k, row) in group.params.chunks(4).enumerate() {
        let origin = origins[k / 4];
        let (x, y) = cells[k % 4];
        let (nx, ny) = (loc.normalise(0, x) as f32, loc.normalise(1, y) as f32);
        assert_eq!(row, &[nx, ny, nx - origin[0], ny - origin[1]], "leaf {k}");
    }
    let rad = predicates()[1].normalise(0, 0.4) as f32;
    assert_eq!(
        e.groups[1].params,
        vec![rad, rad],
        "rad: its threshold alone"
    );

    // The same contexts without the option share their trees.
    let plain = NetConfig {
        relative_predicates: Vec::new(),
        ..net.clone()
    };
    let e = encode(&plain, &ctxs);
    assert_eq!(e.groups[0].nodes.len(), 4);
    assert_eq!(e.groups[0].params.len(), 4 * 2);
}

/// The inference policy against the model run directly on per-sample contexts with their
/// origins: equal for every sample, the same task at two cells embedded apart, and a task met
/// again at a new cell not answered from the cache of the old one.
#[test]
fn inference_embeds_each_task_at_the_agents_cell() {
    let net = net();
    let seed = 11;
    let mut policy = InferencePolicy::new(net.clone(), seed);
    let device = policy::cpu_device();
    let model = weights::build(&net, &device, seed);
    let s = seq(&[
        ("loc(3,4)", "loc(7,7) | rad(0.5)"),
        ("loc(15,2)", "rad(0.5)"),
    ]);
    let ctx = Context {
        props: s.propositions(),
        sequence: s,
    };
    let cells = [(0, 0), (3, 3), (7, 6), (20, 20), (3, 3)];
    let mut obs = Vec::new();
    for &(x, y) in &cells {
        obs.extend(obs_at(x, y));
    }
    let contexts: Vec<&Context> = cells.iter().map(|_| &ctx).collect();

    // The reference: each sample its own context, origin from its own cell.
    let reference = |rows: &[f32], n: usize| {
        let len = net.obs.len();
        let tcs: Vec<TaskContext<'_>> = (0..n)
            .map(|i| TaskContext {
                sequence: &ctx.sequence,
                props: &ctx.props,
                origin: net
                    .agent_cell(&rows[i * len..(i + 1) * len])
                    .map(|c| net.cell_origin(c)),
            })
            .collect();
        let enc = EncodedTensors::new(&net, &encode(&net, &tcs), &device);
        let obs = Tensor::<2>::from_data(TensorData::new(rows.to_vec(), [n, len]), &device);
        let ids = Tensor::<1, Int>::from_data(
            TensorData::new((0..n as i64).collect::<Vec<_>>(), [n]),
            &device,
        );
        let out = model.forward(obs, &enc, ids);
        let flat = |t: Tensor<2>| t.into_data().convert::<f32>().try_to_vec::<f32>().unwrap();
        let value = out
            .value
            .into_data()
            .convert::<f32>()
            .try_to_vec::<f32>()
            .unwrap();
        (flat(out.head), value)
    };

    // One sample at a time first, so every later sample finds the task cached at other cells.
    let len = net.obs.len();
    for i in 0..cells.len() {
        let row = &obs[i * len..(i + 1) * len];
        let got = policy.outputs(row, &contexts[i..i + 1]);
        let (head, value) = reference(row, 1);
        assert!(
            (got.value[0] - value[0]).abs() < 1e-5,
            "sample {i}: {} vs {}",
            got.value[0],
            value[0]
        );
        for (a, b) in got.head.iter().zip(&head) {
            assert!((a - b).abs() < 1e-5, "sample {i}: head {a} vs {b}");
        }
    }
    // Then the whole batch, from the cache.
    let got = policy.outputs(&obs, &contexts);
    let (head, value) = reference(&obs, cells.len());
    for (i, (a, b)) in got.value.iter().zip(&value).enumerate() {
        assert!((a - b).abs() < 1e-5, "batched sample {i}: {a} vs {b}");
    }
    for (a, b) in got.head.iter().zip(&head) {
        assert!((a - b).abs() < 1e-5, "batched head {a} vs {b}");
    }
    assert_eq!(got.value[1], got.value[4], "the same cell, the same output");

    // The cell reaches the sequence embedding: the model on the same observation with the
    // sequence embedded from another cell answers otherwise.
    let row = obs_at(3, 3);
    let shifted = TaskContext {
        sequence: &ctx.sequence,
        props: &ctx.props,
        origin: Some(net.cell_origin(20 * 21 + 20)),
    };
    let enc = EncodedTensors::new(&net, &encode(&net, &[shifted]), &device);
    let ids = Tensor::<1, Int>::from_data(TensorData::new(vec![0i64], [1]), &device);
    let o = Tensor::<2>::from_data(TensorData::new(row, [1, len]), &device);
    let other = model
        .forward(o, &enc, ids)
        .value
        .into_data()
        .try_to_vec::<f32>()
        .unwrap()[0];
    assert!(
        (other - got.value[1]).abs() > 1e-7,
        "the origin changed nothing: {other} vs {}",
        got.value[1]
    );
}

/// Relative predicates are refused where they cannot mean a cell, with the reason.
#[test]
fn relative_predicates_are_checked() {
    let good = net();
    assert_eq!(
        good.check_fits(good.obs, good.action, &good.predicates),
        Ok(())
    );
    let with = |names: &[&str], method: Method, obs: ObsSpace| {
        let cfg = NetConfig {
            relative_predicates: names.iter().map(|s| s.to_string()).collect(),
            method,
            obs,
            grid_coordinates: false,
            ..net()
        };
        cfg.check_fits(obs, cfg.action, &cfg.predicates)
            .unwrap_err()
    };
    let grid = good.obs;
    let err = with(&["rad"], Method::Plato, grid);
    assert!(err.contains("'rad'") && err.contains("no cell"), "{err}");
    let err = with(&["pos"], Method::Plato, grid);
    assert!(err.contains("no predicate for"), "{err}");
    let err = with(&["loc", "loc"], Method::Plato, grid);
    assert!(err.contains("twice"), "{err}");
    let err = with(&["loc"], Method::Ltlgnn, grid);
    assert!(err.contains("PlatoLTL"), "{err}");
    let err = with(&["loc"], Method::Plato, ObsSpace::Vector { dim: 3 });
    assert!(err.contains("grid observations"), "{err}");
}
