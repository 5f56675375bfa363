//! Every limit `kiln serve` puts on its clients, in one place: each has a flag, a default, and a
//! test in `tests/hostile.rs`. Nothing here depends on the rest of the server.

use std::time::Duration;

use clap::Args;

#[derive(Args, Clone, Debug)]
pub struct Limits {
    /// A client must send a request's whole header within this many milliseconds of opening
    /// the connection (or of its previous response), or the connection is closed. Idle
    /// keep-alive connections count.
    #[arg(long, default_value_t = 10_000)]
    pub header_timeout_ms: u64,
    /// A request's whole body must arrive within this many milliseconds, or it gets 408.
    #[arg(long, default_value_t = 30_000)]
    pub body_timeout_ms: u64,
    /// The largest request body, in bytes (413 past it).
    #[arg(long, default_value_t = 16 << 20)]
    pub max_body_bytes: usize,
    /// Bytes of request bodies that may be buffered at once, over all connections; a body that
    /// would go past it gets 503 at once.
    #[arg(long, default_value_t = 64 << 20)]
    pub body_budget_bytes: usize,
    /// The largest lattice a LUT may have, uploaded, watched or baked (422 past it). Compressed
    /// formats count by the lattice they declare: a small Hald PNG can hold a 256³ LUT.
    #[arg(long, default_value_t = lut_tools::lut::MAX_BAKE_SIZE)]
    pub max_lut_size: usize,
    /// The most ops a recipe may have (422 past it).
    #[arg(long, default_value_t = 256)]
    pub max_recipe_ops: usize,
    /// The largest watched file, in bytes; a larger one is not read.
    #[arg(long, default_value_t = 16 << 20)]
    pub max_watch_bytes: u64,
    /// On SIGTERM or Ctrl-C, how long requests in flight, the watcher and the render thread
    /// get to finish, in milliseconds, before they are abandoned.
    #[arg(long, default_value_t = 1500)]
    pub shutdown_ms: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            header_timeout_ms: 10_000,
            body_timeout_ms: 30_000,
            max_body_bytes: 16 << 20,
            body_budget_bytes: 64 << 20,
            max_lut_size: lut_tools::lut::MAX_BAKE_SIZE,
            max_recipe_ops: 256,
            max_watch_bytes: 16 << 20,
            shutdown_ms: 1500,
        }
    }
}

impl Limits {
    pub fn header_timeout(&self) -> Duration {
        Duration::from_millis(self.header_timeout_ms)
    }

    pub fn body_timeout(&self) -> Duration {
        Duration::from_millis(self.body_timeout_ms)
    }

    pub fn shutdown(&self) -> Duration {
        Duration::from_millis(self.shutdown_ms)
    }

    /// Refuses limits that would make the service unusable.
    pub fn check(&self) -> Result<(), String> {
        if self.header_timeout_ms == 0 || self.body_timeout_ms == 0 {
            return Err("--header-timeout-ms and --body-timeout-ms must be above 0".into());
        }
        if self.max_body_bytes == 0 || self.body_budget_bytes < self.max_body_bytes {
            return Err(format!(
                "--body-budget-bytes ({}) must be at least --max-body-bytes ({}), which must be above 0",
                self.body_budget_bytes, self.max_body_bytes
            ));
        }
        let most = lut_tools::lut::MAX_CUBE_SIZE;
        if !(2..=most).contains(&self.max_lut_size) {
            return Err(format!("--max-lut-size must be in 2..={most}"));
        }
        if self.max_recipe_ops == 0 {
            return Err("--max-recipe-ops must be above 0".into());
        }
        Ok(())
    }
}
