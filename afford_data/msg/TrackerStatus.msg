# Output of an image-space object tracker: an ellipse in pixels and its confidence.
std_msgs/Header header
string target
bool valid
float64 center_u
float64 center_v
float64 axis_major
float64 axis_minor
float64 angle
float64 confidence
