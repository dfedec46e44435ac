//! Which states can affect which derivatives, read from the wiring: the structural
//! pattern of the Jacobian df/dx. The stiff solver uses it to evaluate several Jacobian
//! columns with one model evaluation and to factor independent groups of states (two
//! actuators in one model, say) separately, so that cost grows linearly with their number.

use crate::compiled::Compiled;
use crate::solver::JacobianStructure;
use petgraph::unionfind::UnionFind;

/// A set of state indices.
#[derive(Clone, Default)]
struct StateSet(Vec<u64>);

impl StateSet {
    fn new(n: usize) -> Self {
        StateSet(vec![0; n.div_ceil(64)])
    }
    fn insert(&mut self, i: usize) {
        self.0[i / 64] |= 1 << (i % 64);
    }
    /// Adds `other`; tells whether anything was new.
    fn union(&mut self, other: &StateSet) -> bool {
        let mut grew = false;
        for (a, b) in self.0.iter_mut().zip(&other.0) {
            grew |= *b & !*a != 0;
            *a |= b;
        }
        grew
    }
    fn iter(&self) -> impl Iterator<Item = usize> + '_ {
        self.0.iter().enumerate().flat_map(|(w, &bits)| {
            (0..64)
                .filter(move |k| bits >> k & 1 == 1)
                .map(move |k| w * 64 + k)
        })
    }
}

impl Compiled {
    /// The structural pattern of df/dx and the independent groups of states. A block's
    /// outputs may depend on its own states and, through its feedthrough inputs, on
    /// whatever their signals depend on; its derivatives on its own states and on all
    /// its inputs. Constants and sources depend on no state, so a shared supply couples
    /// nothing.
    pub fn jacobian_structure(&self) -> JacobianStructure {
        let n = self.n_states();
        let n_blocks = self.ev.slots.len();
        let mut producer = vec![None; self.ev.signals.len()];
        for (b, s) in self.ev.slots.iter().enumerate() {
            for k in s.outputs.clone() {
                producer[k] = Some(b);
            }
        }
        let own: Vec<StateSet> = self
            .ev
            .slots
            .iter()
            .map(|s| {
                let mut set = StateSet::new(n);
                s.states.clone().for_each(|i| set.insert(i));
                set
            })
            .collect();
        // What each block's outputs depend on: a fixpoint over the feedthrough graph
        // (algebraic loops are cycles in it).
        let mut out = own.clone();
        let mut changed = true;
        while changed {
            changed = false;
            for b in 0..n_blocks {
                for k in self.ev.slots[b].inputs.clone() {
                    if let (true, Some(p)) = (self.input_direct[k], producer[self.ev.input_map[k]])
                    {
                        if p != b {
                            let from = out[p].clone();
                            changed |= out[b].union(&from);
                        }
                    }
                }
            }
        }
        let mut cols: Vec<Vec<usize>> = vec![Vec::new(); n];
        for (b, s) in self.ev.slots.iter().enumerate() {
            if s.states.is_empty() {
                continue;
            }
            let mut deps = own[b].clone();
            for k in s.inputs.clone() {
                if let Some(p) = producer[self.ev.input_map[k]] {
                    deps.union(&out[p]);
                }
            }
            for j in deps.iter() {
                cols[j].extend(s.states.clone());
            }
        }
        let mut sets = UnionFind::<usize>::new(n);
        for (j, rows) in cols.iter().enumerate() {
            for &i in rows {
                sets.union(i, j);
            }
        }
        let mut group_of_root: Vec<Option<usize>> = vec![None; n];
        let mut groups: Vec<Vec<usize>> = Vec::new();
        for i in 0..n {
            let g = *group_of_root[sets.find(i)].get_or_insert_with(|| {
                groups.push(Vec::new());
                groups.len() - 1
            });
            groups[g].push(i);
        }
        for rows in &mut cols {
            rows.sort_unstable();
        }
        JacobianStructure { groups, rows: cols }
    }

    /// The state indices in groups whose derivatives depend only on states of the same
    /// group, in increasing order of their first state.
    pub fn independent_state_groups(&self) -> Vec<Vec<usize>> {
        self.jacobian_structure().groups
    }
}
