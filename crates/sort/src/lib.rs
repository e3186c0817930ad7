//! The interactive sorting loop of the paper's Algorithm 1 and its policies (single-shot, random,
//! GP-IPM threshold, fused evidence, information gain), and the experiments that regenerate the
//! paper's tables.
//!
//! It composes the perception crates and drives the world through its action interface; it knows
//! nothing about file formats or how results are drawn.
