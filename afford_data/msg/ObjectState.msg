# Simulator truth for one object: its id, pose in the world frame and twist. Only on /groundtruth/...
std_msgs/Header header
string object_id
geometry_msgs/Pose pose
geometry_msgs/Twist twist
