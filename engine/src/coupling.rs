//! Which states can affect which: the states of a compiled model split into groups that
//! never influence each other's derivatives (independent actuators in one model, say),
//! so that the stiff solver can use a block-diagonal Jacobian and stay linear in their
//! number.

use crate::compiled::Compiled;
use petgraph::unionfind::UnionFind;

impl Compiled {
    /// The state indices in groups whose derivatives depend only on states of the same
    /// group, in increasing order of their first state. Found from the wiring: two blocks
    /// share a group when a signal that can carry state information runs between them (a
    /// signal carries it when its block has states or reads such a signal; constants and
    /// sources do not, so a shared supply does not couple what it feeds).
    pub fn independent_state_groups(&self) -> Vec<Vec<usize>> {
        let n_blocks = self.slots.len();
        let mut producer = vec![None; self.signals.len()];
        for (b, s) in self.slots.iter().enumerate() {
            for k in s.outputs.clone() {
                producer[k] = Some(b);
            }
        }
        let sources = |b: usize| {
            self.input_map[self.slots[b].inputs.clone()]
                .iter()
                .filter_map(|&sig| producer[sig])
        };
        let mut carries: Vec<bool> = self.slots.iter().map(|s| !s.states.is_empty()).collect();
        let mut changed = true;
        while changed {
            changed = false;
            for b in 0..n_blocks {
                if !carries[b] && sources(b).any(|p| carries[p]) {
                    carries[b] = true;
                    changed = true;
                }
            }
        }
        let mut sets = UnionFind::<usize>::new(n_blocks);
        for b in 0..n_blocks {
            for p in sources(b).filter(|&p| carries[p]) {
                sets.union(p, b);
            }
        }
        let mut group_of_root: Vec<Option<usize>> = vec![None; n_blocks];
        let mut groups: Vec<Vec<usize>> = Vec::new();
        for (b, s) in self.slots.iter().enumerate() {
            if s.states.is_empty() {
                continue;
            }
            let root = sets.find(b);
            let g = *group_of_root[root].get_or_insert_with(|| {
                groups.push(Vec::new());
                groups.len() - 1
            });
            groups[g].extend(s.states.clone());
        }
        for g in &mut groups {
            g.sort_unstable();
        }
        groups.sort_by_key(|g| g[0]);
        groups
    }
}
