//! The catalogue of block kinds the compiler can build. The engine defines the
//! mechanism; the `blocks` crate fills it.

use crate::block::Built;
use crate::diagram::ParamValue;
use crate::expr::Scope;
use crate::params::{ParamResult, ParamUse, Params};
use indexmap::IndexMap;

/// Builds a block from its parameters.
pub type BuildFn = fn(&Params) -> ParamResult<Built>;

/// One block kind: its name in model files, its palette category, a one-line summary
/// and its builder.
#[derive(Clone, Copy)]
pub struct BlockKind {
    pub name: &'static str,
    pub category: &'static str,
    pub summary: &'static str,
    pub build: BuildFn,
}

/// All known block kinds, in palette order.
#[derive(Clone, Default)]
pub struct Registry {
    kinds: IndexMap<&'static str, BlockKind>,
}

impl Registry {
    pub fn new() -> Self {
        Registry::default()
    }
    pub fn add(&mut self, kind: BlockKind) {
        self.kinds.insert(kind.name, kind);
    }
    pub fn get(&self, name: &str) -> Option<&BlockKind> {
        self.kinds.get(name)
    }
    pub fn kinds(&self) -> impl Iterator<Item = &BlockKind> {
        self.kinds.values()
    }
    pub fn names(&self) -> impl Iterator<Item = &'static str> + '_ {
        self.kinds.keys().copied()
    }

    /// Builds a kind with the given parameters (no model scope) and reports its
    /// interface and the parameters it reads, for the palette and the inspector.
    pub fn describe(
        &self,
        name: &str,
        values: &IndexMap<String, ParamValue>,
    ) -> Option<ParamResult<(Built, Vec<ParamUse>)>> {
        let kind = self.get(name)?;
        let scope = Scope::new();
        let params = Params::new(values, &scope);
        Some((kind.build)(&params).map(|b| (b, params.used())))
    }
}
