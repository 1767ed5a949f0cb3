//! PNG line charts: the library's ([`learner::plot`]), which training runs draw with too.

pub use learner::plot::{Band, Series, band_chart, line_chart};
