//! Point filters: pass-through (keep points inside limits along an axis) and voxel grid
//! (one centroid per occupied voxel, as PCL's VoxelGrid). (Being written: see issue #3.)
