//! The arrays hierarchies are made of, for tools that lay them out elsewhere (the GPU
//! buffers, the viewer's subtree view) or check them. A user who builds and traces needs
//! none of this: the layouts may change between versions.

pub use crate::bvh::{Hulls, Node};
pub use crate::geom::rotations::Frame;
pub use crate::wide::{
    FrameColumns, TriBlock, WideNode, WideParts, LANES, MAX_LEAF, MAX_TRIANGLES, WIDTH,
};
