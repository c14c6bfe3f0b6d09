//! The compiled-kernel cache of a Gpu, keyed by the kernel's spec (its own source hashed, never
//! its includes expanded: a registered name keeps one text).

use std::any::Any;
use std::collections::HashMap;
use std::sync::{Arc, Mutex};

/// What tells two compiled kernels apart.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub(crate) struct KernelKey {
    pub lib: &'static str,
    pub source_hash: u64,
    pub entry: String,
    pub includes: Vec<String>,
    pub defines: Vec<(String, (u8, u32))>,
    pub constants: Vec<(String, (u8, u32))>,
    pub dynamic: Vec<String>,
    pub zero_workgroup: bool,
    pub checks: bool,
}

/// Compiled kernels by key (type-erased, so that the Gpu need not know the kernel type).
#[derive(Default)]
pub(crate) struct Cache {
    map: Mutex<HashMap<KernelKey, Arc<dyn Any + Send + Sync>>>,
}

impl Cache {
    pub fn get(&self, key: &KernelKey) -> Option<Arc<dyn Any + Send + Sync>> {
        self.map.lock().ok()?.get(key).cloned()
    }

    pub fn insert(&self, key: KernelKey, v: Arc<dyn Any + Send + Sync>) {
        if let Ok(mut m) = self.map.lock() {
            m.insert(key, v);
        }
    }

    pub fn len(&self) -> usize {
        self.map.lock().map(|m| m.len()).unwrap_or(0)
    }
}
