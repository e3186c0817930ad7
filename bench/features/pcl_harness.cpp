// PCL 1.13 side of the gpsort features bench and reference data.
//
//   pcl_harness extract SCENE.pcd OUTDIR [VOXEL]
//       Cut every ground-truth object (label >= 20, id = label / 10) out of a mOSD scene and write
//       OUTDIR/<scene>_obj<id>.pcd, plus OUTDIR/<scene>_objects.pcd with all object points.
//       With VOXEL (metres) each output is first reduced by pcl::VoxelGrid. ASCII, 9 digits,
//       so every float survives the round trip.
//   pcl_harness reference CLUSTER.pcd NORMAL_RADIUS FPFH_RADIUS OUT_PREFIX
//       PCL normals (NormalEstimation, radius) and FPFH (FPFHEstimation, radius) of a cluster.
//       Points whose PCL normal is NaN are dropped first. Writes OUT_PREFIX.pcd (PointNormal,
//       ASCII, 9 digits) and OUT_PREFIX.fpfh (raw little-endian float32, N x 33, row-major).
//       The FPFH is computed from the points and normals as re-read from OUT_PREFIX.pcd.
//   pcl_harness time CLOUD.pcd NORMAL_RADIUS FPFH_RADIUS THREADS REPEATS
//       Best-of-REPEATS wall time of NormalEstimationOMP + FPFHEstimationOMP, printed as one
//       JSON line.
#include <pcl/features/fpfh.h>
#include <pcl/features/fpfh_omp.h>
#include <pcl/features/normal_3d.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <string>

namespace {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;

std::string stem(const std::string &path) {
  auto slash = path.find_last_of('/');
  std::string base = slash == std::string::npos ? path : path.substr(slash + 1);
  auto dot = base.find_last_of('.');
  return dot == std::string::npos ? base : base.substr(0, dot);
}

Cloud::Ptr voxelise(const Cloud::Ptr &in, float leaf) {
  if (leaf <= 0) return in;
  Cloud::Ptr out(new Cloud);
  pcl::VoxelGrid<pcl::PointXYZ> grid;
  grid.setInputCloud(in);
  grid.setLeafSize(leaf, leaf, leaf);
  grid.filter(*out);
  return out;
}

template <typename C> void write_ascii(const std::string &path, const C &cloud) {
  pcl::PCDWriter writer;
  if (writer.writeASCII(path, cloud, 9) != 0) {
    std::fprintf(stderr, "cannot write %s\n", path.c_str());
    std::exit(1);
  }
}

int extract(const std::string &scene, const std::string &outdir, float leaf) {
  pcl::PointCloud<pcl::PointXYZRGBL> in;
  if (pcl::io::loadPCDFile(scene, in) != 0) return 1;
  std::map<unsigned, Cloud::Ptr> objects;
  Cloud::Ptr all(new Cloud);
  for (const auto &p : in) {
    if (p.label < 20 || !std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) continue;
    auto &c = objects[p.label / 10];
    if (!c) c.reset(new Cloud);
    c->push_back(pcl::PointXYZ(p.x, p.y, p.z));
    all->push_back(pcl::PointXYZ(p.x, p.y, p.z));
  }
  const std::string base = outdir + "/" + stem(scene);
  for (auto &[id, c] : objects) {
    auto v = voxelise(c, leaf);
    write_ascii(base + "_obj" + std::to_string(id) + ".pcd", *v);
    std::printf("%s_obj%u.pcd %zu\n", base.c_str(), id, v->size());
  }
  auto v = voxelise(all, leaf);
  write_ascii(base + "_objects.pcd", *v);
  std::printf("%s_objects.pcd %zu\n", base.c_str(), v->size());
  return 0;
}

int reference(const std::string &in_path, double nr, double fr, const std::string &prefix) {
  Cloud::Ptr cloud(new Cloud);
  if (pcl::io::loadPCDFile(in_path, *cloud) != 0) return 1;
  pcl::PointCloud<pcl::Normal> normals;
  pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
  ne.setInputCloud(cloud);
  ne.setRadiusSearch(nr);
  ne.compute(normals);

  pcl::PointCloud<pcl::PointNormal> kept;
  for (std::size_t i = 0; i < cloud->size(); ++i) {
    const auto &n = normals[i];
    if (!std::isfinite(n.normal_x) || !std::isfinite(n.curvature)) continue;
    pcl::PointNormal p;
    p.x = (*cloud)[i].x; p.y = (*cloud)[i].y; p.z = (*cloud)[i].z;
    p.normal_x = n.normal_x; p.normal_y = n.normal_y; p.normal_z = n.normal_z;
    p.curvature = n.curvature;
    kept.push_back(p);
  }
  write_ascii(prefix + ".pcd", kept);

  // Re-read what was written, so the FPFH is a function of the committed file alone.
  pcl::PointCloud<pcl::PointNormal> again;
  if (pcl::io::loadPCDFile(prefix + ".pcd", again) != 0) return 1;
  Cloud::Ptr xyz(new Cloud);
  pcl::PointCloud<pcl::Normal>::Ptr nrm(new pcl::PointCloud<pcl::Normal>);
  for (const auto &p : again) {
    xyz->push_back(pcl::PointXYZ(p.x, p.y, p.z));
    nrm->push_back(pcl::Normal(p.normal_x, p.normal_y, p.normal_z));
  }
  pcl::PointCloud<pcl::FPFHSignature33> fpfh;
  pcl::FPFHEstimation<pcl::PointXYZ, pcl::Normal, pcl::FPFHSignature33> fe;
  fe.setInputCloud(xyz);
  fe.setInputNormals(nrm);
  fe.setRadiusSearch(fr);
  fe.compute(fpfh);
  std::ofstream out(prefix + ".fpfh", std::ios::binary);
  for (const auto &f : fpfh) out.write(reinterpret_cast<const char *>(f.histogram), 33 * sizeof(float));
  std::printf("%s: %zu of %zu points with normals\n", prefix.c_str(), kept.size(), cloud->size());
  return out ? 0 : 1;
}

int time_it(const std::string &path, double nr, double fr, int threads, int repeats) {
  Cloud::Ptr cloud(new Cloud);
  if (pcl::io::loadPCDFile(path, *cloud) != 0) return 1;
  double best_n = 1e30, best_f = 1e30;
  for (int r = 0; r < repeats; ++r) {
    auto t0 = std::chrono::steady_clock::now();
    pcl::PointCloud<pcl::Normal>::Ptr normals(new pcl::PointCloud<pcl::Normal>);
    pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> ne(threads);
    ne.setInputCloud(cloud);
    ne.setRadiusSearch(nr);
    ne.compute(*normals);
    auto t1 = std::chrono::steady_clock::now();
    pcl::PointCloud<pcl::FPFHSignature33> fpfh;
    pcl::FPFHEstimationOMP<pcl::PointXYZ, pcl::Normal, pcl::FPFHSignature33> fe(threads);
    fe.setInputCloud(cloud);
    fe.setInputNormals(normals);
    fe.setRadiusSearch(fr);
    fe.compute(fpfh);
    auto t2 = std::chrono::steady_clock::now();
    best_n = std::min(best_n, std::chrono::duration<double>(t1 - t0).count());
    best_f = std::min(best_f, std::chrono::duration<double>(t2 - t1).count());
  }
  std::printf("{\"impl\":\"pcl\",\"file\":\"%s\",\"points\":%zu,\"normals_s\":%.6f,\"fpfh_s\":%.6f}\n",
              path.c_str(), cloud->size(), best_n, best_f);
  return 0;
}

}  // namespace

int main(int argc, char **argv) {
  const std::string mode = argc > 1 ? argv[1] : "";
  if (mode == "extract" && (argc == 4 || argc == 5))
    return extract(argv[2], argv[3], argc == 5 ? std::atof(argv[4]) : 0.0f);
  if (mode == "reference" && argc == 6)
    return reference(argv[2], std::atof(argv[3]), std::atof(argv[4]), argv[5]);
  if (mode == "time" && argc == 7)
    return time_it(argv[2], std::atof(argv[3]), std::atof(argv[4]), std::atoi(argv[5]), std::atoi(argv[6]));
  std::fprintf(stderr, "usage: see the comment at the top of pcl_harness.cpp\n");
  return 2;
}
