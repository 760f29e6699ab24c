//! `lf-ros2`: `lf` with ROS 2 over DDS (`lf drive --ros2`, `lf plant --ros2`; docs/ros2.md).
//! An `lf` built without the `ros2` feature runs this one for those commands.

fn main() -> std::process::ExitCode {
    lf_cli::main()
}
