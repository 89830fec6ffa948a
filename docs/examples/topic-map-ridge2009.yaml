# Topic map of a ROS 1 push rig for `afford convert --protocol ridge2009` (docs/real-robot.md).
# The rig: a Bumblebee stereo head (rectified intensity, a depth image in mm, their camera info) and a
# RealSense colour camera published through compressed_image_transport, recorded with `rosbag record`
# in the root namespace, so the bag stores relative names. Relative names are read as absolute ones
# (`tf_static` is `/tf_static`), so topics that already have the contract's name need no entry.
# `afford convert --protocol ridge2009 --list-topics` prints the names and types this maps onto.
version: 1
topics:
  trial_events: /afford/trial                                   # afford_msgs/TrialEvent, from the rig's driver
  bumblebee/left/image_rect: /stereo/left/image_raw             # sensor_msgs/Image mono8
  bumblebee/depth/image: /stereo/depth/image_raw                # sensor_msgs/Image 16UC1 (mm) or 32FC1 (m)
  bumblebee/left/camera_info: /stereo/left/camera_info          # sensor_msgs/CameraInfo
  realsense/color/image_raw/compressed: /camera/color/image_raw # sensor_msgs/CompressedImage (jpeg or png)
  realsense/color/camera_info: /camera/color/camera_info        # sensor_msgs/CameraInfo
