# A trial boundary or phase, with the trial's parameters, on /afford/trial.
# phase is one of: trial_start, tool_view, pre_capture, action_start, action_end, post_capture, trial_end.
std_msgs/Header header
string protocol
string session
uint32 trial_index
string phase
string object_id
string action
uint64 seed
# Every other protocol parameter as a JSON object (approach offset, tool, pose, push region, ...).
string parameters_json
