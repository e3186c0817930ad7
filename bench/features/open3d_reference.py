"""Open3D 0.20's FPFH of a reference cluster, given the points AND normals of the PCD file
(the PCL normals the harness wrote), for gpsort's `FpfhVariant::Open3d` test.

    python3 open3d_reference.py CLUSTER.pcd RADIUS OUT.fpfh

writes raw little-endian float32, N x 33, row-major (same layout as the PCL reference)."""

import sys

import numpy as np
import open3d as o3d

pcd = o3d.io.read_point_cloud(sys.argv[1])
assert pcd.has_normals(), "the cluster file must carry normals"
feat = o3d.pipelines.registration.compute_fpfh_feature(
    pcd, o3d.geometry.KDTreeSearchParamRadius(float(sys.argv[2])))
np.ascontiguousarray(feat.data.T, dtype="<f4").tofile(sys.argv[3])
print(f"{sys.argv[3]}: {feat.data.shape[1]} points")
