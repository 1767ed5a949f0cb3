//! policies' integration tests, one binary (one link) for all: bundles, the forward kernel
//! against candle, PPO.

mod bundle;
mod forward;
mod memory;
mod ppo;
mod slots;
