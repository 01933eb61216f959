//! Concrete sequences for a task shape, valid on the current configuration ("valid predicate
//! parameters are sampled based on the reset environment configuration").
//!
//! Formulae are disjunctions of instances (plus XYXY conjunctions), built with
//! `proto::BoolFormula::or`, so one instance is the bare proposition and none is `false`.
//!
//! - **RGBZoneEnv**: instances are the four zone colours. Step `i` draws reach and avoid from
//!   the colours not reached at step `i − 1` (the agent is still in that zone when step `i`
//!   starts), avoid disjoint from reach; counts are clipped to what is available.
//! - **XYZEnv / XYXYEnv**: every instance is a fresh position, at the proposition set's
//!   minimum distance from the task's other positions and from the agent.
//! - **FalloutWorld**: cells come from the proposition set, thresholds too. Per step the avoid
//!   cells (and, with probability `p_rad`, a `rad` instance) are drawn first, then the reach
//!   cells among those reachable from the previous step's goals without meeting that avoid;
//!   with probability `p_block` the first avoided cell is then moved onto a shortest path to
//!   the first goal, where the goals stay reachable around it; with probability `p_near`
//!   a step's threshold is redrawn as the highest of 8 draws that this path still crosses,
//!   where start and goals stay under it and the goal reachable. With `p_same_rad` every
//!   step takes the first step's threshold; with `p_keep_avoid` a step avoids the previous
//!   step's cells again; with `p_avoid_next` a step's first fresh avoided cell is the next
//!   step's goal (otherwise a cell is avoided or reached at one step at most).
//!   Start and goals must lie at or under the task's lowest threshold and be reachable
//!   through such cells ([`FalloutWorld::task_feasible`], the paper's validity check); the map
//!   is redrawn when no such task exists. Every task returned is feasible by construction.

use proto::{BoolFormula, Proposition, ReachAvoid, Sequence};
use rand::Rng;
use rand::seq::{IndexedRandom, SliceRandom};

use super::{RadStayShape, ReachAvoidShape, ReachStayShape, TaskShape};
use crate::env::fallout::{self, FalloutWorld, reachable};
use crate::env::{AnyEnv, EnvKind, EnvRng};
use crate::propsets::sample_positions;
use crate::tasks::SequenceSpec;

/// Samples a sequence of `shape` on `env`, or `None` when the configuration admits none
/// (FalloutWorld redraws its map up to 100 times before giving up).
pub fn sample(shape: &TaskShape, env: &mut AnyEnv, rng: &mut EnvRng) -> Option<SequenceSpec> {
    match (shape, env) {
        (TaskShape::ReachAvoid(s), AnyEnv::RgbZone(e)) => {
            Some(rgb_reach_avoid(s, e.colours(), rng))
        }
        (TaskShape::ReachStay(s), AnyEnv::RgbZone(e)) => Some(rgb_reach_stay(s, e.colours(), rng)),
        (TaskShape::ReachAvoid(s), env @ (AnyEnv::Xyz(_) | AnyEnv::Xyxy(_))) => {
            points_reach_avoid(s, env, rng)
        }
        (TaskShape::ReachAvoid(s), AnyEnv::Fallout(w)) => {
            redraw(w, rng, |w, rng| fallout_reach_avoid(s, w, rng))
        }
        (TaskShape::RadStay(s), AnyEnv::Fallout(w)) => {
            redraw(w, rng, |w, rng| fallout_rad_stay(s, w, rng))
        }
        (shape, env) => {
            crate::env::warn_once(
                format!("shape:{shape:?}:{}", crate::env::Env::kind(env)),
                || {
                    format!(
                        "task shape {shape:?} does not apply to {}; sampling a one-step reach",
                        crate::env::Env::kind(env)
                    )
                },
            );
            sample(
                &TaskShape::ReachAvoid(ReachAvoidShape::plain(1, 1, 0)),
                env,
                rng,
            )
        }
    }
}

/// Whether the curriculum's reaches (β⁺) on `env` ever hold the literal `p` (`positive`) or
/// `¬p`: every sampler's reach is a disjunction of positive instances (XYXY's conjunctions
/// too) and ε, but FalloutWorld's `rad` is only avoided, and reached negated in the radiation
/// stay (`(¬rad, rad)`).
pub fn reaches_literal(env: EnvKind, p: &Proposition, positive: bool) -> bool {
    let rad = env == EnvKind::Fallout && p.predicate() == "rad";
    positive != rad
}

fn or_of(props: impl IntoIterator<Item = Proposition>) -> BoolFormula {
    BoolFormula::or(props.into_iter().map(BoolFormula::Prop))
}

fn at(c: &[f64; 3]) -> Proposition {
    Proposition::instance("at", c.to_vec())
}

fn rgb_reach_avoid(s: &ReachAvoidShape, colours: &[[f64; 3]; 4], rng: &mut EnvRng) -> SequenceSpec {
    let n = s.n.draw(rng).max(1);
    let mut last: Vec<usize> = Vec::new();
    let mut steps = Vec::with_capacity(n as usize);
    for _ in 0..n {
        let mut cand: Vec<usize> = (0..colours.len()).filter(|i| !last.contains(i)).collect();
        if cand.is_empty() {
            // Only when a configured reach spans every colour.
            cand = (0..colours.len()).collect();
        }
        cand.shuffle(rng);
        let r = (s.reach.draw(rng) as usize).clamp(1, cand.len());
        let a = (s.avoid.draw(rng) as usize).min(cand.len() - r);
        let reach: Vec<usize> = cand[..r].to_vec();
        let avoid = &cand[r..r + a];
        steps.push(ReachAvoid {
            reach: or_of(reach.iter().map(|&i| at(&colours[i]))),
            avoid: or_of(avoid.iter().map(|&i| at(&colours[i]))),
        });
        last = reach;
    }
    SequenceSpec {
        sequence: Sequence::new(steps),
        repeat_last: 0,
    }
}

fn rgb_reach_stay(s: &ReachStayShape, colours: &[[f64; 3]; 4], rng: &mut EnvRng) -> SequenceSpec {
    let mut idx: Vec<usize> = (0..colours.len()).collect();
    idx.shuffle(rng);
    let p = at(&colours[idx[0]]);
    let a = (s.avoid.draw(rng) as usize).min(idx.len() - 1);
    let avoid = or_of(idx[1..1 + a].iter().map(|&i| at(&colours[i])));
    SequenceSpec {
        sequence: Sequence::new(vec![
            ReachAvoid {
                reach: BoolFormula::Epsilon,
                avoid,
            },
            ReachAvoid {
                reach: BoolFormula::Prop(p.clone()),
                avoid: !BoolFormula::Prop(p),
            },
        ]),
        repeat_last: s.stay.max(1),
    }
}

fn points_reach_avoid(s: &ReachAvoidShape, env: &AnyEnv, rng: &mut EnvRng) -> Option<SequenceSpec> {
    let (dim, name, agents): (usize, &str, Vec<Vec<f64>>) = match env {
        AnyEnv::Xyz(e) => (3, "pos", vec![e.position().as_slice().to_vec()]),
        AnyEnv::Xyxy(e) => (
            2,
            "xy",
            e.points().iter().map(|p| p.as_slice().to_vec()).collect(),
        ),
        _ => return None,
    };
    let min_d = crate::env::Env::propset(env).min_distance();
    let mut used: Vec<Vec<f64>> = Vec::new();
    let fresh = |k: usize, used: &mut Vec<Vec<f64>>, rng: &mut EnvRng| {
        let ps = sample_positions(dim, k, min_d, used, &agents, rng)?;
        used.extend(ps.iter().cloned());
        Some(
            ps.into_iter()
                .map(|p| Proposition::instance(name, p))
                .collect::<Vec<_>>(),
        )
    };
    let n = s.n.draw(rng).max(1);
    let mut steps = Vec::with_capacity(n as usize);
    let mut prev_single: Option<Proposition> = None;
    for i in 0..n {
        let (mut r, rc) = if s.scaffold {
            if i == 0 { (1, 0) } else { (0, 1) }
        } else {
            (s.reach.draw(rng) as usize, s.reach_conj.draw(rng) as usize)
        };
        if r + rc == 0 {
            r = 1;
        }
        let mut reach: Vec<BoolFormula> = fresh(r, &mut used, rng)?
            .into_iter()
            .map(BoolFormula::Prop)
            .collect();
        for _ in 0..rc {
            let pair = match (&prev_single, s.scaffold) {
                (Some(p), true) => {
                    let mut q = fresh(1, &mut used, rng)?;
                    vec![p.clone(), q.remove(0)]
                }
                _ => fresh(2, &mut used, rng)?,
            };
            reach.push(BoolFormula::and(pair.into_iter().map(BoolFormula::Prop)));
        }
        let a = s.avoid.draw(rng) as usize;
        let ac = s.avoid_conj.draw(rng) as usize;
        let mut avoid: Vec<BoolFormula> = fresh(a, &mut used, rng)?
            .into_iter()
            .map(BoolFormula::Prop)
            .collect();
        for _ in 0..ac {
            let pair = fresh(2, &mut used, rng)?;
            avoid.push(BoolFormula::and(pair.into_iter().map(BoolFormula::Prop)));
        }
        prev_single = match reach.first() {
            Some(BoolFormula::Prop(p)) if r == 1 && rc == 0 => Some(p.clone()),
            _ => None,
        };
        steps.push(ReachAvoid {
            reach: BoolFormula::or(reach),
            avoid: BoolFormula::or(avoid),
        });
    }
    Some(SequenceSpec {
        sequence: Sequence::new(steps),
        repeat_last: 0,
    })
}

/// Tries `f` on the current map (20 times), then on up to 99 redrawn maps.
fn redraw(
    w: &mut FalloutWorld,
    rng: &mut EnvRng,
    mut f: impl FnMut(&FalloutWorld, &mut EnvRng) -> Option<SequenceSpec>,
) -> Option<SequenceSpec> {
    for k in 0..100 {
        if k > 0 {
            w.redraw_until(rng, |_| true);
        }
        for _ in 0..20 {
            if let Some(s) = f(w, rng) {
                return Some(s);
            }
        }
    }
    None
}

fn fallout_reach_avoid(
    s: &ReachAvoidShape,
    w: &FalloutWorld,
    rng: &mut EnvRng,
) -> Option<SequenceSpec> {
    let n = s.n.draw(rng).max(1) as usize;
    let set = crate::env::Env::propset(w);
    // Thresholds first: the lowest one bounds the start and every goal.
    let mut tols: Vec<Option<f64>> = (0..n)
        .map(|_| (rng.random::<f64>() < s.p_rad).then(|| set.sample_rad(rng)))
        .collect();
    // Draws happen only where a knob asks for them, so other shapes keep their streams.
    if s.p_same_rad > 0.0 && rng.random::<f64>() < s.p_same_rad {
        let first = tols.iter().flatten().next().copied();
        for t in tols.iter_mut().filter(|t| t.is_some()) {
            *t = first;
        }
    }
    let mut tol_min = tols.iter().flatten().copied().reduce(f64::min);
    let start = w.agent();
    if !w.safe(tol_min, start) {
        return None;
    }
    let set_locs: Vec<usize> = set
        .locs()
        .iter()
        .map(|c| fallout::cell_index(c[0] as usize, c[1] as usize))
        .collect();
    if set_locs.is_empty() {
        return None;
    }
    let mut used: Vec<usize> = vec![start];
    let mut frontier: Vec<usize> = vec![start];
    let mut goals: Vec<usize> = Vec::new();
    let mut steps = Vec::with_capacity(n);
    let mut step_tols = Vec::with_capacity(n);
    // The previous step's avoided cells, and the goal that it promised this step.
    let mut prev_avoid: Vec<usize> = Vec::new();
    let mut promised: Option<usize> = None;
    for (i, &drawn) in tols.iter().enumerate() {
        let mut tol = drawn;
        let a = s.avoid.draw(rng) as usize;
        let mut avoid_locs: Vec<usize> = Vec::with_capacity(a);
        if i > 0 && s.p_keep_avoid > 0.0 && rng.random::<f64>() < s.p_keep_avoid {
            avoid_locs.extend(prev_avoid.iter().filter(|&&c| Some(c) != promised));
        }
        let kept = avoid_locs.len();
        let want = a.max(kept);
        for _ in 0..a * 8 {
            if avoid_locs.len() == want {
                break;
            }
            let c = set_locs[rng.random_range(0..set_locs.len())];
            if !used.contains(&c) && !avoid_locs.contains(&c) {
                avoid_locs.push(c);
            }
        }
        if avoid_locs.len() < want {
            return None;
        }
        // A promise replaces the first fresh cell with one that can be a goal (under every
        // threshold of the task), to be reached at the next step.
        let promise = i + 1 < n
            && want > kept
            && s.p_avoid_next > 0.0
            && rng.random::<f64>() < s.p_avoid_next;
        if promise {
            let goals: Vec<usize> = set_locs
                .iter()
                .copied()
                .filter(|&c| !used.contains(&c) && !avoid_locs.contains(&c) && w.safe(tol_min, c))
                .collect();
            avoid_locs[kept] = *goals.choose(rng)?;
        }
        let passable = |c: usize| !avoid_locs.contains(&c) && w.safe(tol, c);
        let region = reachable(&frontier, passable);
        let mut cand: Vec<usize> = set_locs
            .iter()
            .copied()
            .filter(|&c| region[c] && !used.contains(&c) && w.safe(tol_min, c))
            .collect();
        let r = (s.reach.draw(rng) as usize).max(1);
        let mut reach: Vec<usize> = Vec::with_capacity(r);
        if let Some(g) = promised {
            if !region[g] || !w.safe(tol_min, g) {
                return None;
            }
            reach.push(g);
        }
        if cand.len() < r - reach.len() {
            return None;
        }
        cand.shuffle(rng);
        let fill = r - reach.len();
        reach.extend_from_slice(&cand[..fill]);
        if tol.is_some() && s.p_near > 0.0 && rng.random::<f64>() < s.p_near {
            let keep: Vec<usize> = [start]
                .iter()
                .chain(&goals)
                .chain(&reach)
                .copied()
                .collect();
            if let Some(t) = near_threshold(w, rng, &frontier, reach[0], &avoid_locs, &keep) {
                tol = Some(t);
                tol_min = tol_min.map(|m| m.min(t));
            }
        }
        // A blocking cell replaces the first fresh one where the goals stay reachable
        // without it (not a promised goal, which must stay under every threshold).
        if want > kept && !promise && s.p_block > 0.0 && rng.random::<f64>() < s.p_block {
            let rest: Vec<usize> = avoid_locs
                .iter()
                .enumerate()
                .filter(|&(k, _)| k != kept)
                .map(|(_, &c)| c)
                .collect();
            let open = |c: usize| !rest.contains(&c) && w.safe(tol, c);
            if let Some(path) = fallout::shortest_path(&frontier, reach[0], open) {
                let inner: Vec<usize> = path[1..path.len().saturating_sub(1)]
                    .iter()
                    .copied()
                    .filter(|c| set_locs.contains(c) && !used.contains(c) && !reach.contains(c))
                    .collect();
                if let Some(&block) = inner.choose(rng) {
                    let around = reachable(&frontier, |c| c != block && open(c));
                    if reach.iter().all(|&g| around[g]) {
                        avoid_locs[kept] = block;
                    }
                }
            }
        }
        promised = promise.then(|| avoid_locs[kept]);
        prev_avoid = avoid_locs.clone();
        used.extend(&avoid_locs);
        used.extend(&reach);
        goals.extend(&reach);
        frontier = reach.clone();
        let mut avoid: Vec<Proposition> =
            avoid_locs.iter().map(|&c| fallout::loc_prop(c)).collect();
        if let Some(t) = tol {
            avoid.push(fallout::rad_prop(t));
        }
        step_tols.push(tol);
        steps.push(ReachAvoid {
            reach: or_of(reach.iter().map(|&c| fallout::loc_prop(c))),
            avoid: or_of(avoid),
        });
    }
    let all_tols: Vec<f64> = step_tols.iter().flatten().copied().collect();
    if !w.task_feasible(&goals, &all_tols) {
        return None;
    }
    Some(SequenceSpec {
        sequence: Sequence::new(steps),
        repeat_last: 0,
    })
}

/// A threshold of the set (of 8 draws) that the shortest path from `frontier` to `goal`
/// around `avoid` crosses by the least margin, where `keep` (start and goals) stay at or under
/// it and `goal` reachable under it; `None` where no draw qualifies.
fn near_threshold(
    w: &FalloutWorld,
    rng: &mut EnvRng,
    frontier: &[usize],
    goal: usize,
    avoid: &[usize],
    keep: &[usize],
) -> Option<f64> {
    let path = fallout::shortest_path(frontier, goal, |c| !avoid.contains(&c))?;
    let rad = w.radiation();
    let peak = path.iter().map(|&c| f64::from(rad[c])).fold(0.0, f64::max);
    let set = crate::env::Env::propset(w);
    let mut best: Option<f64> = None;
    for _ in 0..8 {
        let t = set.sample_rad(rng);
        let crossed = t < peak;
        let closer = best.is_none_or(|b| t > b);
        if crossed && closer && keep.iter().all(|&c| w.safe(Some(t), c)) {
            let around = reachable(frontier, |c| !avoid.contains(&c) && w.safe(Some(t), c));
            if around[goal] {
                best = Some(t);
            }
        }
    }
    best
}

fn fallout_rad_stay(s: &RadStayShape, w: &FalloutWorld, rng: &mut EnvRng) -> Option<SequenceSpec> {
    let tol = crate::env::Env::propset(w).sample_rad(rng);
    // The start is safe (the validity rule), so a safe cell to stay in exists.
    if !w.safe(Some(tol), w.agent()) {
        return None;
    }
    let rad = BoolFormula::Prop(fallout::rad_prop(tol));
    Some(SequenceSpec {
        sequence: Sequence::new(vec![
            ReachAvoid {
                reach: BoolFormula::Epsilon,
                avoid: BoolFormula::False,
            },
            ReachAvoid {
                reach: !rad.clone(),
                avoid: rad,
            },
        ]),
        repeat_last: s.stay.max(1),
    })
}
