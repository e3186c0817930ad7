//! Showing results: colour-coded semantic clouds, rendered pictures, plots and exports to the
//! viewers robotics people use.
//!
//! It draws what it is given; it knows nothing about how labels or probabilities were computed.
