// PCL's table-top pipeline, as the paper (and PCL's tutorials) build it, with the thresholds of
// gpsort's Euclidean baseline (`gpsort segment --method euclidean`, `Params::euclidean_baseline`):
//
//   PassThrough z in [0.3, 2.0] -> SACSegmentation (RANSAC plane, distance 0.01, 1000 iterations,
//   optimized coefficients; SACMODEL_PERPENDICULAR_PLANE with --axis) -> ProjectInliers ->
//   ConvexHull (2-D) -> ExtractPolygonalPrismData (0.01 .. 0.5 m) ->
//   EuclideanClusterExtraction (tolerance 0.02, 100 .. 300000 points, kd-tree).
//
// Usage:
//   pcl_segment OUT_DIR IN.pcd...        write OUT_DIR/<name>.pcd with fields x y z label
//                                        (input width x height; 0 none, 1 table, 2.. objects
//                                        by decreasing size)
//   pcl_segment --time N IN.pcd          run the pipeline N times on one cloud (I/O excluded)
//                                        and print the median time per stage
// Options (before the positional arguments): --axis x,y,z  --angle degrees (default 30).
#include <pcl/ModelCoefficients.h>
#include <pcl/filters/passthrough.h>
#include <pcl/filters/project_inliers.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>
#include <pcl/segmentation/extract_polygonal_prism_data.h>
#include <pcl/segmentation/sac_segmentation.h>
#include <pcl/surface/convex_hull.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

using Cloud = pcl::PointCloud<pcl::PointXYZ>;
using Clock = std::chrono::steady_clock;

struct Options {
  bool axis = false;
  Eigen::Vector3f up{0, -1, 0};
  double angle_deg = 30.0;
};

struct StageTimes {
  double pass = 0, plane = 0, hull = 0, prism = 0, cluster = 0, total = 0;
};

static double ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

// One run of the pipeline; returns a label per input point.
static std::vector<uint32_t> segment(const Cloud::ConstPtr &cloud, const Options &opt,
                                     StageTimes &t) {
  auto t0 = Clock::now();
  pcl::IndicesPtr kept(new pcl::Indices);
  pcl::PassThrough<pcl::PointXYZ> pass;
  pass.setInputCloud(cloud);
  pass.setFilterFieldName("z");
  pass.setFilterLimits(0.3f, 2.0f);
  pass.filter(*kept);
  auto t1 = Clock::now();

  pcl::SACSegmentation<pcl::PointXYZ> seg;
  seg.setOptimizeCoefficients(true);
  if (opt.axis) {
    seg.setModelType(pcl::SACMODEL_PERPENDICULAR_PLANE);
    seg.setAxis(opt.up);
    seg.setEpsAngle(opt.angle_deg * M_PI / 180.0);
  } else {
    seg.setModelType(pcl::SACMODEL_PLANE);
  }
  seg.setMethodType(pcl::SAC_RANSAC);
  seg.setDistanceThreshold(0.01);
  seg.setMaxIterations(1000);
  seg.setInputCloud(cloud);
  seg.setIndices(kept);
  pcl::PointIndices::Ptr inliers(new pcl::PointIndices);
  pcl::ModelCoefficients::Ptr coeff(new pcl::ModelCoefficients);
  seg.segment(*inliers, *coeff);
  auto t2 = Clock::now();

  std::vector<uint32_t> labels(cloud->size(), 0);
  if (inliers->indices.empty()) {
    t.pass += ms(t0, t1);
    t.plane += ms(t1, t2);
    t.total += ms(t0, t2);
    return labels;
  }
  Cloud::Ptr projected(new Cloud);
  pcl::ProjectInliers<pcl::PointXYZ> proj;
  proj.setModelType(pcl::SACMODEL_PLANE);
  proj.setInputCloud(cloud);
  proj.setIndices(inliers);
  proj.setModelCoefficients(coeff);
  proj.filter(*projected);
  Cloud::Ptr hull(new Cloud);
  pcl::ConvexHull<pcl::PointXYZ> chull;
  chull.setInputCloud(projected);
  chull.setDimension(2);
  chull.reconstruct(*hull);
  auto t3 = Clock::now();

  pcl::PointIndices::Ptr objects(new pcl::PointIndices);
  pcl::ExtractPolygonalPrismData<pcl::PointXYZ> prism;
  prism.setInputCloud(cloud);
  prism.setIndices(kept);
  prism.setInputPlanarHull(hull);
  prism.setHeightLimits(0.01, 0.5);
  prism.segment(*objects);
  auto t4 = Clock::now();

  std::vector<pcl::PointIndices> clusters;
  if (!objects->indices.empty()) {
    pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
    pcl::EuclideanClusterExtraction<pcl::PointXYZ> ec;
    ec.setClusterTolerance(0.02);
    ec.setMinClusterSize(100);
    ec.setMaxClusterSize(300000);
    ec.setSearchMethod(tree);
    ec.setInputCloud(cloud);
    ec.setIndices(objects);
    ec.extract(clusters);
  }
  auto t5 = Clock::now();

  for (auto i : inliers->indices) labels[i] = 1;
  // PCL returns clusters sorted by decreasing size.
  for (std::size_t k = 0; k < clusters.size(); ++k)
    for (auto i : clusters[k].indices) labels[i] = static_cast<uint32_t>(2 + k);
  t.pass += ms(t0, t1);
  t.plane += ms(t1, t2);
  t.hull += ms(t2, t3);
  t.prism += ms(t3, t4);
  t.cluster += ms(t4, t5);
  t.total += ms(t0, t5);
  return labels;
}

static Cloud::Ptr load(const std::string &path) {
  Cloud::Ptr cloud(new Cloud);
  if (pcl::io::loadPCDFile(path, *cloud) < 0) {
    std::fprintf(stderr, "pcl_segment: cannot read %s\n", path.c_str());
    std::exit(1);
  }
  return cloud;
}

int main(int argc, char **argv) {
  Options opt;
  int timing = 0;
  int a = 1;
  for (; a < argc; ++a) {
    std::string s = argv[a];
    if (s == "--time" && a + 1 < argc) {
      timing = std::atoi(argv[++a]);
    } else if (s == "--axis" && a + 1 < argc) {
      opt.axis = true;
      if (std::sscanf(argv[++a], "%f,%f,%f", &opt.up[0], &opt.up[1], &opt.up[2]) != 3) {
        std::fprintf(stderr, "pcl_segment: --axis wants x,y,z\n");
        return 2;
      }
    } else if (s == "--angle" && a + 1 < argc) {
      opt.angle_deg = std::atof(argv[++a]);
    } else {
      break;
    }
  }
  if (timing > 0) {
    if (a >= argc) {
      std::fprintf(stderr, "usage: pcl_segment --time N IN.pcd\n");
      return 2;
    }
    auto cloud = load(argv[a]);
    std::vector<StageTimes> runs;
    for (int r = 0; r < timing; ++r) {
      StageTimes t;
      segment(cloud, opt, t);
      runs.push_back(t);
    }
    std::sort(runs.begin(), runs.end(),
              [](const StageTimes &x, const StageTimes &y) { return x.total < y.total; });
    const StageTimes &m = runs[runs.size() / 2];
    std::printf("pcl: median of %d runs: total %.2f ms (pass %.2f, plane %.2f, hull %.2f, "
                "prism %.2f, cluster %.2f)\n",
                timing, m.total, m.pass, m.plane, m.hull, m.prism, m.cluster);
    return 0;
  }
  if (argc - a < 2) {
    std::fprintf(stderr, "usage: pcl_segment [--axis x,y,z --angle deg] OUT_DIR IN.pcd...\n"
                         "       pcl_segment --time N IN.pcd\n");
    return 2;
  }
  std::string out_dir = argv[a++];
  for (; a < argc; ++a) {
    std::string in = argv[a];
    auto cloud = load(in);
    StageTimes t;
    auto labels = segment(cloud, opt, t);
    pcl::PointCloud<pcl::PointXYZL> out;
    out.width = cloud->width;
    out.height = cloud->height;
    out.is_dense = false;
    out.resize(cloud->size());
    for (std::size_t i = 0; i < cloud->size(); ++i) {
      out[i].x = (*cloud)[i].x;
      out[i].y = (*cloud)[i].y;
      out[i].z = (*cloud)[i].z;
      out[i].label = labels[i];
    }
    std::string name = in.substr(in.find_last_of('/') + 1);
    if (pcl::io::savePCDFileBinary(out_dir + "/" + name, out) < 0) {
      std::fprintf(stderr, "pcl_segment: cannot write %s/%s\n", out_dir.c_str(), name.c_str());
      return 1;
    }
    std::printf("%s: %.1f ms\n", name.c_str(), t.total);
  }
  return 0;
}
