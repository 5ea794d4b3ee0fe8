//! The ROS message definitions that the writers embed as MCAP schemas, in the concatenated
//! form `ros2 bag record` writes: the type's `.msg` text, then for each dependency a line of
//! 80 `=`, `MSG: pkg/Type` and that type's text. Foxglove and `mcap-ros2-support` need the
//! dependencies spelled out, since they have no ROS installation to look them up in.

const SEP: &str =
    "================================================================================\n";

const TIME: (&str, &str) = ("builtin_interfaces/Time", "int32 sec\nuint32 nanosec\n");
const HEADER: (&str, &str) = (
    "std_msgs/Header",
    "builtin_interfaces/Time stamp\nstring frame_id\n",
);
const POINT: (&str, &str) = ("geometry_msgs/Point", "float64 x\nfloat64 y\nfloat64 z\n");
const QUATERNION: (&str, &str) = (
    "geometry_msgs/Quaternion",
    "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
);
const POSE: (&str, &str) = (
    "geometry_msgs/Pose",
    "Point position\nQuaternion orientation\n",
);
const VECTOR3: (&str, &str) = ("geometry_msgs/Vector3", "float64 x\nfloat64 y\nfloat64 z\n");
const TWIST: (&str, &str) = ("geometry_msgs/Twist", "Vector3 linear\nVector3 angular\n");
const POSE_COV: (&str, &str) = (
    "geometry_msgs/PoseWithCovariance",
    "Pose pose\nfloat64[36] covariance\n",
);
const TWIST_COV: (&str, &str) = (
    "geometry_msgs/TwistWithCovariance",
    "Twist twist\nfloat64[36] covariance\n",
);

fn concat(main: &str, deps: &[(&str, &str)]) -> String {
    let mut s = main.to_string();
    for (name, text) in deps {
        s.push_str(SEP);
        s.push_str("MSG: ");
        s.push_str(name);
        s.push('\n');
        s.push_str(text);
    }
    s
}

/// `geometry_msgs/msg/PoseStamped`.
pub fn pose_stamped() -> String {
    concat(
        "std_msgs/Header header\ngeometry_msgs/Pose pose\n",
        &[HEADER, TIME, POSE, POINT, QUATERNION],
    )
}

/// `geometry_msgs/msg/Twist`.
pub fn twist() -> String {
    concat(TWIST.1, &[VECTOR3])
}

/// `nav_msgs/msg/Odometry`.
pub fn odometry() -> String {
    concat(
        "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\ngeometry_msgs/TwistWithCovariance twist\n",
        &[
            HEADER, TIME, POSE_COV, POSE, POINT, QUATERNION, TWIST_COV, TWIST, VECTOR3,
        ],
    )
}

const TRANSFORM: (&str, &str) = (
    "geometry_msgs/Transform",
    "Vector3 translation\nQuaternion rotation\n",
);
const TRANSFORM_STAMPED: (&str, &str) = (
    "geometry_msgs/TransformStamped",
    "std_msgs/Header header\nstring child_frame_id\nTransform transform\n",
);

/// `geometry_msgs/msg/TransformStamped`.
pub fn transform_stamped() -> String {
    concat(
        TRANSFORM_STAMPED.1,
        &[HEADER, TIME, TRANSFORM, VECTOR3, QUATERNION],
    )
}

/// `tf2_msgs/msg/TFMessage`.
pub fn tf_message() -> String {
    concat(
        "geometry_msgs/TransformStamped[] transforms\n",
        &[
            TRANSFORM_STAMPED,
            HEADER,
            TIME,
            TRANSFORM,
            VECTOR3,
            QUATERNION,
        ],
    )
}

/// The ROS 2 definition of a type ingest reads without a mapping
/// (`dnnctl_ingest::extract::SUPPORTED_TYPES`), for storage that does not carry its definitions
/// (rosbag2 sqlite3 before schema version 4, i.e. up to ROS 2 Humble). `pkg/Type` or
/// `pkg/msg/Type`.
pub fn ros2_builtin(name: &str) -> Option<String> {
    let ty = name.replace("/msg/", "/");
    let stamped = |main: &str, deps: &[(&str, &str)]| {
        let mut all = vec![HEADER, TIME];
        all.extend_from_slice(deps);
        concat(main, &all)
    };
    Some(match ty.as_str() {
        "geometry_msgs/PoseStamped" => pose_stamped(),
        "geometry_msgs/Twist" => twist(),
        "nav_msgs/Odometry" => odometry(),
        "geometry_msgs/TransformStamped" => transform_stamped(),
        "tf2_msgs/TFMessage" => tf_message(),
        "geometry_msgs/PoseWithCovarianceStamped" => stamped(
            "std_msgs/Header header\ngeometry_msgs/PoseWithCovariance pose\n",
            &[POSE_COV, POSE, POINT, QUATERNION],
        ),
        "geometry_msgs/TwistStamped" => stamped(
            "std_msgs/Header header\ngeometry_msgs/Twist twist\n",
            &[TWIST, VECTOR3],
        ),
        "geometry_msgs/Vector3Stamped" => stamped(
            "std_msgs/Header header\ngeometry_msgs/Vector3 vector\n",
            &[VECTOR3],
        ),
        "geometry_msgs/PointStamped" => stamped(
            "std_msgs/Header header\ngeometry_msgs/Point point\n",
            &[POINT],
        ),
        _ => return None,
    })
}
