//! Exact feasibility of a finite specification in FalloutWorld: whether *any* agent could
//! meet it from an episode's start within the step limit, and in how few steps.
//!
//! The map's validity check (the paper's) only asks that every goal be reachable from the
//! start below the thresholds; a specification can still be impossible on a valid map, e.g.
//! `!loc0 U loc1` where every safe path to `loc1` crosses `loc0`. Evaluations use this as
//! the exact ceiling of the success rate: breadth-first search over the product of the grid
//! (deterministic moves, [`moved`]) and the episode's automaton, each move reading the
//! labels of the cell it enters and each ε-jump costing one step without moving, exactly as
//! [`crate::vec_env::step_slot`] and [`crate::tasks::LtlTask`] count them.

use automaton_service::Ldba;

use crate::env::fallout::{ACTIONS, CELLS, FalloutWorld, moved};
use crate::env::{Env, Probe};

/// One step of a witness run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Move {
    /// A grid action (`0..ACTIONS`, as [`FalloutWorld`]'s `step` reads it).
    Action(usize),
    /// The ε-action, jumping to this automaton state.
    Epsilon(usize),
}

/// A shortest run that meets the finite specification `ldba` from `world`'s current agent
/// cell and the automaton's initial state within `limit` steps (the run's last step takes an
/// accepting transition), or `None` when no run does. `probes` are `ldba.atoms` compiled
/// for `world`.
pub fn shortest_success(
    world: &FalloutWorld,
    ldba: &Ldba,
    probes: &[Probe],
    limit: u32,
) -> Option<Vec<Move>> {
    // The assignment read on entering each cell.
    let mut probe_world = world.clone();
    let mut truth = vec![false; probes.len() * CELLS];
    for (c, t) in truth
        .chunks_mut(probes.len().max(1))
        .enumerate()
        .take(CELLS)
    {
        probe_world.set_agent(c);
        probe_world.label(probes, &mut t[..probes.len()]);
    }
    let letter = |c: usize| &truth[c * probes.len()..(c + 1) * probes.len()];
    let nq = ldba.num_states();
    let index = |c: usize, q: usize| q * CELLS + c;
    // Predecessor of each visited product state: (previous index, move); the start has none.
    let mut parent: Vec<Option<(usize, Move)>> = vec![None; nq * CELLS];
    let start = index(world.agent(), ldba.initial);
    let unseen = |parent: &[Option<(usize, Move)>], j: usize| j != start && parent[j].is_none();
    let mut frontier = vec![start];
    let witness = |parent: &[Option<(usize, Move)>], mut at: usize, last: Move| {
        let mut moves = vec![last];
        while let Some((prev, m)) = parent[at] {
            moves.push(m);
            at = prev;
        }
        moves.reverse();
        moves
    };
    for _depth in 0..limit {
        let mut next = Vec::new();
        for &i in &frontier {
            let (q, c) = (i / CELLS, i % CELLS);
            for a in 0..ACTIONS {
                let n = moved(c, a);
                // An assignment outside the alphabet ends an episode (invalid), as a sink does.
                let Ok(step) = ldba.step(q, letter(n)) else {
                    continue;
                };
                if step.sink {
                    continue;
                }
                if step.accepting {
                    return Some(witness(&parent, i, Move::Action(a)));
                }
                let j = index(n, step.next);
                if unseen(&parent, j) {
                    parent[j] = Some((i, Move::Action(a)));
                    next.push(j);
                }
            }
            for &t in ldba.epsilon(q) {
                let j = index(c, t);
                if unseen(&parent, j) {
                    parent[j] = Some((i, Move::Epsilon(t)));
                    next.push(j);
                }
            }
        }
        if next.is_empty() {
            return None;
        }
        frontier = next;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::fallout::{FalloutConfig, cell_index, loc_prop, rad_prop};
    use crate::env::{AnyEnv, EnvConfig, EnvKind, EnvRng};
    use crate::propsets::PropSet;
    use crate::tasks::templates::templates_for;
    use crate::tasks::{LtlTask, SpecKind, Status};
    use automaton_service::{Options, translate};
    use proto::Proposition;
    use rand::{Rng, SeedableRng};

    fn world() -> FalloutWorld {
        let cfg = EnvConfig::new(EnvKind::Fallout);
        FalloutWorld::new(
            FalloutConfig::default(),
            PropSet::build(cfg.kind, &cfg.props),
        )
    }

    /// Plays `moves` from the world's state through the automaton as the evaluation does:
    /// the status at the first step that ends the episode and that step's number.
    fn replay(
        world: &FalloutWorld,
        ldba: &Ldba,
        probes: &[Probe],
        moves: &[Move],
    ) -> (Status, usize) {
        let mut w = world.clone();
        let mut task = LtlTask::new(ldba.clone());
        let mut truth = vec![false; probes.len()];
        let mut obs = vec![0.0; 2 * CELLS];
        w.write_obs(&mut obs);
        for (n, m) in moves.iter().enumerate() {
            let p = match *m {
                Move::Action(a) => {
                    w.step(&[a as f32], &mut obs);
                    w.label(probes, &mut truth);
                    task.step(&truth)
                }
                Move::Epsilon(t) => {
                    task.set_epsilon_target(Some(t));
                    task.epsilon()
                }
            };
            if p.is_done() {
                return (p.status, n + 1);
            }
        }
        (Status::Running, moves.len())
    }

    fn translate_for(world: &FalloutWorld, formula: &str, props: &[Proposition]) -> Ldba {
        let opts = Options {
            constraints: world.constraints(props),
            ..Options::default()
        };
        translate(formula, &opts).expect("formula translates")
    }

    /// A wall of radiation with one gap, and the gap is `loc0`: `!loc0 U loc1` is impossible
    /// beyond the wall and possible on the near side; without `!loc0` the way is through the
    /// gap, in exactly the grid distance.
    #[test]
    fn a_goal_in_the_only_gap_blocks_the_way() {
        let mut w = world();
        let mut rad = [0f32; CELLS];
        for y in 0..21 {
            if y != 10 {
                rad[cell_index(10, y)] = 1.0;
            }
        }
        w.set_radiation(&rad);
        w.set_agent(cell_index(2, 10));
        let gap = loc_prop(cell_index(10, 10));
        let far = loc_prop(cell_index(18, 3));
        let near = loc_prop(cell_index(4, 17));
        let r = rad_prop(0.5);
        let probe = |ps: &[Proposition]| ps.iter().map(|p| w.compile(p)).collect::<Vec<_>>();
        let case = |f: String, props: &[Proposition]| {
            let ldba = translate_for(&w, &f, props);
            let probes: Vec<Probe> = probe(&ldba.atoms);
            (ldba, probes)
        };
        let (ldba, probes) = case(
            format!("!({gap} | {r}) U {far}"),
            &[gap.clone(), r.clone(), far.clone()],
        );
        assert_eq!(shortest_success(&w, &ldba, &probes, 300), None);
        let (ldba, probes) = case(format!("!{r} U {far}"), &[r.clone(), far.clone()]);
        let path = shortest_success(&w, &ldba, &probes, 300).expect("through the gap");
        // From (2,10) to (18,3) through (10,10): 8 + 8 + 7 moves.
        assert_eq!(path.len(), 23);
        assert_eq!(replay(&w, &ldba, &probes, &path), (Status::Success, 23));
        assert_eq!(shortest_success(&w, &ldba, &probes, 22), None);
        let (ldba, probes) = case(format!("!({gap} | {r}) U {near}"), &[gap, r, near]);
        let path = shortest_success(&w, &ldba, &probes, 300).expect("near side");
        assert_eq!(path.len(), 2 + 7);
    }

    /// Differential, on FalloutWorld's finite templates bound as the evaluation binds them
    /// (valid maps, with and without the map's facts): each witness replays to success at
    /// exactly its last step, and no random walk succeeds in fewer steps or where the search
    /// finds no run.
    #[test]
    fn witnesses_replay_and_random_walks_never_beat_them() {
        let mut rng = EnvRng::seed_from_u64(11);
        let (mut feasible, mut infeasible, mut walks_won) = (0, 0, 0);
        let templates: Vec<_> = templates_for(EnvKind::Fallout)
            .filter(|t| t.kind != SpecKind::Infinite)
            .collect();
        assert!(templates.len() >= 10);
        for round in 0..120 {
            let mut cfg = EnvConfig::new(EnvKind::Fallout);
            cfg.map_constraints = round % 2 == 1;
            let mut env = AnyEnv::new(&cfg);
            env.reset(&mut rng, &[]);
            let template = templates[round % templates.len()];
            let Ok(inst) = template.instantiate(&mut env, &mut rng) else {
                continue;
            };
            let ldba = inst.translate().expect("template translates");
            let AnyEnv::Fallout(w) = &env else {
                unreachable!("a FalloutWorld template binds on FalloutWorld")
            };
            let probes: Vec<Probe> = ldba.atoms.iter().map(|p| w.compile(p)).collect();
            // Short enough that some bound templates cannot be met in time.
            let limit = 30;
            let best = shortest_success(w, &ldba, &probes, limit);
            match &best {
                Some(path) => {
                    feasible += 1;
                    assert!(path.len() as u32 <= limit);
                    let n = path.len();
                    assert_eq!(
                        replay(w, &ldba, &probes, path),
                        (Status::Success, n),
                        "{}",
                        inst.formula
                    );
                }
                None => infeasible += 1,
            }
            for _ in 0..50 {
                // A random walk, biased towards the goals' side, with random ε-jumps.
                let mut walk = Vec::new();
                let mut task = LtlTask::new(ldba.clone());
                let mut probe_world = w.clone();
                let mut truth = vec![false; probes.len()];
                let mut obs = vec![0.0; 2 * CELLS];
                for _ in 0..limit {
                    let eps = task.epsilon_targets().to_vec();
                    let p = if !eps.is_empty() && rng.random_bool(0.2) {
                        let t = eps[rng.random_range(0..eps.len())];
                        task.set_epsilon_target(Some(t));
                        walk.push(Move::Epsilon(t));
                        task.epsilon()
                    } else {
                        let a = rng.random_range(0..ACTIONS);
                        walk.push(Move::Action(a));
                        probe_world.step(&[a as f32], &mut obs);
                        probe_world.label(&probes, &mut truth);
                        task.step(&truth)
                    };
                    if p.is_done() {
                        break;
                    }
                }
                let (status, n) = replay(w, &ldba, &probes, &walk);
                if status == Status::Success {
                    walks_won += 1;
                    let best = best.as_ref().unwrap_or_else(|| {
                        panic!(
                            "{}: a random walk succeeded where the search found no run",
                            inst.formula
                        )
                    });
                    assert!(
                        best.len() <= n,
                        "{}: walk {n} < shortest {}",
                        inst.formula,
                        best.len()
                    );
                }
            }
        }
        println!("{feasible} feasible, {infeasible} not, {walks_won} walks succeeded");
        // Each outcome occurs, so the comparisons test something.
        assert!(
            feasible > 10 && infeasible > 10 && walks_won > 10,
            "{feasible} feasible, {infeasible} not, {walks_won} walks succeeded"
        );
    }
}
