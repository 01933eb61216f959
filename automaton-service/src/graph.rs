//! Graph algorithms on automata: strongly connected components.

use rustc_hash::FxHashMap;

/// Strongly connected components of the subgraph induced by `nodes` (Tarjan, iterative so deep
/// automata cannot overflow the stack). Components come out in reverse topological order:
/// every edge leaving a component points to one listed earlier.
pub fn tarjan(nodes: &[usize], succ: impl Fn(usize) -> Vec<usize>) -> Vec<Vec<usize>> {
    let mut index: FxHashMap<usize, usize> = FxHashMap::default();
    let mut low: FxHashMap<usize, usize> = FxHashMap::default();
    let mut on_stack: FxHashMap<usize, bool> = FxHashMap::default();
    let mut stack: Vec<usize> = Vec::new();
    let mut comps = Vec::new();
    let mut counter = 0;
    for &root in nodes {
        if index.contains_key(&root) {
            continue;
        }
        // Each frame: (node, successors, next successor position).
        let mut frames: Vec<(usize, Vec<usize>, usize)> = Vec::new();
        index.insert(root, counter);
        low.insert(root, counter);
        counter += 1;
        stack.push(root);
        on_stack.insert(root, true);
        frames.push((root, succ(root), 0));
        while let Some(frame) = frames.last_mut() {
            let v = frame.0;
            if frame.2 < frame.1.len() {
                let w = frame.1[frame.2];
                frame.2 += 1;
                if let std::collections::hash_map::Entry::Vacant(slot) = index.entry(w) {
                    slot.insert(counter);
                    low.insert(w, counter);
                    counter += 1;
                    stack.push(w);
                    on_stack.insert(w, true);
                    let s = succ(w);
                    frames.push((w, s, 0));
                } else if on_stack.get(&w).copied().unwrap_or(false) {
                    let lw = index[&w];
                    let lv = low[&v];
                    low.insert(v, lv.min(lw));
                }
            } else {
                frames.pop();
                if let Some(parent) = frames.last() {
                    let p = parent.0;
                    let lp = low[&p].min(low[&v]);
                    low.insert(p, lp);
                }
                if low[&v] == index[&v] {
                    let mut comp = Vec::new();
                    while let Some(w) = stack.pop() {
                        on_stack.insert(w, false);
                        comp.push(w);
                        if w == v {
                            break;
                        }
                    }
                    comp.sort_unstable();
                    comps.push(comp);
                }
            }
        }
    }
    comps
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn components_in_reverse_topological_order() {
        // 0 -> 1 -> 2 -> 1, 2 -> 3, 3 -> 3, 4 -> 0
        let adj: Vec<Vec<usize>> = vec![vec![1], vec![2], vec![1, 3], vec![3], vec![0]];
        let comps = tarjan(&[0, 1, 2, 3, 4], |v| adj[v].clone());
        assert_eq!(comps, vec![vec![3], vec![1, 2], vec![0], vec![4]]);
    }

    #[test]
    fn deep_chain_does_not_overflow() {
        let n = 200_000;
        let nodes: Vec<usize> = (0..n).collect();
        let comps = tarjan(&nodes, |v| if v + 1 < n { vec![v + 1] } else { vec![] });
        assert_eq!(comps.len(), n);
    }
}
