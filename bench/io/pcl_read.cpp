// Times PCL's pcl::io::loadPCDFile on the files given, the same way bench/io/gpsort-read times
// gpsort: one warm-up pass, then REPS passes; prints one line per mode:
//   <mode> <median ms per file> <valid points summed over the files>
// Modes: "pcl_blob" loads into pcl::PCLPointCloud2 (decode only), "pcl_typed" into
// pcl::PointCloud<pcl::PointXYZRGBA> (decode and convert to points, like gpsort's Cloud).
#include <pcl/common/point_tests.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

template <typename Load>
static double median_ms(const std::vector<std::string>& files, int reps, Load load) {
  std::vector<double> ms;
  for (const auto& f : files) load(f);  // warm the page cache
  for (int r = 0; r < reps; ++r) {
    for (const auto& f : files) {
      auto t0 = std::chrono::steady_clock::now();
      load(f);
      auto t1 = std::chrono::steady_clock::now();
      ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
    }
  }
  std::sort(ms.begin(), ms.end());
  return ms[ms.size() / 2];
}

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s REPS FILE...\n", argv[0]);
    return 2;
  }
  pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
  const int reps = std::atoi(argv[1]);
  std::vector<std::string> files(argv + 2, argv + argc);

  long valid = 0;
  for (const auto& f : files) {
    pcl::PointCloud<pcl::PointXYZRGBA> cloud;
    if (pcl::io::loadPCDFile(f, cloud) < 0) {
      std::fprintf(stderr, "PCL could not read %s\n", f.c_str());
      return 1;
    }
    for (const auto& p : cloud.points) valid += pcl::isFinite(p) ? 1 : 0;
  }
  double blob = median_ms(files, reps, [](const std::string& f) {
    pcl::PCLPointCloud2 cloud;
    pcl::io::loadPCDFile(f, cloud);
  });
  double typed = median_ms(files, reps, [](const std::string& f) {
    pcl::PointCloud<pcl::PointXYZRGBA> cloud;
    pcl::io::loadPCDFile(f, cloud);
  });
  std::printf("pcl_blob %.3f %ld\n", blob, valid);
  std::printf("pcl_typed %.3f %ld\n", typed, valid);
  return 0;
}
