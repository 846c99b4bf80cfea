//! Node identifiers shared by the element trees and the cluster hierarchy.
//!
//! A link's source may be an element (a piece of an input face) or a cluster (a set of
//! faces); both are named by one 32-bit [`NodeId`] whose top bit says which, so a link stays
//! 16 bytes.

/// An element index or a cluster index in one `u32`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct NodeId(u32);

/// What a [`NodeId`] names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Node {
    Element(usize),
    Cluster(usize),
}

const CLUSTER_BIT: u32 = 1 << 31;

/// Most elements (and clusters) a hierarchy may hold: indices must leave the top bit free.
pub const MAX_NODES: usize = (CLUSTER_BIT - 1) as usize;

impl NodeId {
    /// Element `i` (`i < MAX_NODES`, checked by the caller).
    pub fn element(i: usize) -> NodeId {
        debug_assert!(i < MAX_NODES);
        NodeId(i as u32)
    }

    /// Cluster `i` (`i < MAX_NODES`, checked by the caller).
    pub fn cluster(i: usize) -> NodeId {
        debug_assert!(i < MAX_NODES);
        NodeId(i as u32 | CLUSTER_BIT)
    }

    pub fn node(self) -> Node {
        if self.0 & CLUSTER_BIT != 0 {
            Node::Cluster((self.0 & !CLUSTER_BIT) as usize)
        } else {
            Node::Element(self.0 as usize)
        }
    }

    /// The raw value, for seeding random streams.
    pub fn raw(self) -> u32 {
        self.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_round_trip_and_differ_by_kind() {
        assert_eq!(NodeId::element(7).node(), Node::Element(7));
        assert_eq!(NodeId::cluster(7).node(), Node::Cluster(7));
        assert_ne!(NodeId::element(7), NodeId::cluster(7));
    }
}
