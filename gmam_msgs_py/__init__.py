"""Python side of the gmam_msgs interfaces: converters and the rosbags typestore."""
