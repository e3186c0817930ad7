//! The label convention of the modified Object Segmentation Database (mOSD), the one place it
//! is decoded: 0 (and 10–19) ignore, 1–9 the supporting table, 20 and above an object whose
//! number is `label / 10` (so the parts 40 and 41 of a severely occluded object are one
//! object, 4). gpsort's simulator writes its ground truth in the same convention (object `id`
//! as `10 · (id + 2)`), and segmentation scoring, the ROS truth labeller and the simulator's
//! realism measures read it through [`decode`].

/// What one mOSD label says about its point.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum MosdLabel {
    /// Not scored (unlabelled, or outside the table top).
    Ignore,
    /// Part of the supporting table.
    Table,
    /// Part of object number `label / 10` (2, 3, …).
    Object(u32),
}

/// Decode one label.
pub const fn decode(label: u32) -> MosdLabel {
    match label {
        1..=9 => MosdLabel::Table,
        l if l >= 20 => MosdLabel::Object(l / 10),
        _ => MosdLabel::Ignore,
    }
}

/// The label of object number `n` (≥ 2): `10 · n`, the first label [`decode`] reads as it.
pub const fn object_label(n: u32) -> u32 {
    10 * n
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_convention_round_trips_and_groups_occluded_parts() {
        assert_eq!(decode(0), MosdLabel::Ignore);
        assert_eq!(decode(1), MosdLabel::Table);
        assert_eq!(decode(9), MosdLabel::Table);
        assert_eq!(decode(10), MosdLabel::Ignore);
        assert_eq!(decode(19), MosdLabel::Ignore);
        assert_eq!(decode(40), MosdLabel::Object(4));
        assert_eq!(decode(41), MosdLabel::Object(4));
        for n in 2..100 {
            assert_eq!(decode(object_label(n)), MosdLabel::Object(n));
        }
    }
}
