//! Rewrite a PCD (any encoding, e.g. mOSD's binary_compressed) as an uncompressed binary PCD,
//! whose data block is a PointCloud2 data block: the ROS 2 peer of bench/ros/ros2.sh publishes
//! it as is.
//!
//!     cargo run --release -p gpsort-ros --example binary_pcd -- IN.pcd OUT.pcd

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [input, output] = args.as_slice() else {
        return Err("usage: binary_pcd IN.pcd OUT.pcd".into());
    };
    let cloud = gpsort_cloud::io::read(std::path::Path::new(input))?;
    gpsort_cloud::io::write_pcd(
        std::path::Path::new(output),
        &cloud,
        gpsort_cloud::io::PcdEncoding::Binary,
    )?;
    Ok(())
}
