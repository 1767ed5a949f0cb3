pub mod launch;
pub mod plot;
pub mod ppo;
pub mod simulate;
pub mod stats;
pub mod train;
