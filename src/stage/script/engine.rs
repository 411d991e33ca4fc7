//! The sandboxed Rhai engine stage scripts run in: no module imports (a resolver that finds
//! nothing), no `eval`, strict variables, explicit limits on everything a script could grow
//! (operations, call depth, expression depth, strings, arrays, maps, variables, functions) and a
//! wall-clock stop. Owns the limits; the stage API is registered by the loader.

use std::time::{Duration, Instant};

use rhai::Engine;

/// Limits of one script run (documented in the README).
#[derive(Clone, Copy, Debug)]
pub struct Limits {
    pub max_bytes: u64,
    pub operations: u64,
    pub call_levels: usize,
    pub expr_depth: usize,
    pub fn_expr_depth: usize,
    pub string_len: usize,
    pub array_len: usize,
    pub map_len: usize,
    pub variables: usize,
    pub functions: usize,
    pub wall_clock: Duration,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_bytes: 4 << 20,
            operations: 20_000_000,
            call_levels: 48,
            expr_depth: 96,
            fn_expr_depth: 64,
            string_len: 1 << 16,
            array_len: 1 << 17,
            map_len: 1 << 10,
            variables: 1 << 12,
            functions: 1 << 10,
            wall_clock: Duration::from_secs(1),
        }
    }
}

/// An engine with the sandbox applied; the clock starts now.
pub fn sandboxed(limits: Limits) -> Engine {
    let mut e = Engine::new();
    e.set_module_resolver(rhai::module_resolvers::DummyModuleResolver::new());
    e.disable_symbol("eval");
    e.disable_symbol("import");
    e.set_strict_variables(true);
    e.set_max_modules(0);
    e.set_max_operations(limits.operations);
    e.set_max_call_levels(limits.call_levels);
    e.set_max_expr_depths(limits.expr_depth, limits.fn_expr_depth);
    e.set_max_string_size(limits.string_len);
    e.set_max_array_size(limits.array_len);
    e.set_max_map_size(limits.map_len);
    e.set_max_variables(limits.variables);
    e.set_max_functions(limits.functions);
    // A stage prints nothing; `print` and `debug` are accepted and dropped.
    e.on_print(|_| {});
    e.on_debug(|_, _, _| {});
    let start = Instant::now();
    let budget = limits.wall_clock;
    e.on_progress(move |ops| {
        if ops % 4096 == 0 && start.elapsed() > budget {
            Some(format!("the script ran for more than {:.1} s and was stopped", budget.as_secs_f32()).into())
        } else {
            None
        }
    });
    e
}
