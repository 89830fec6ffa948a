"""ridge2013: the human push experiment of Ridge & Ude (2013), sections II and IV.

Five household objects after the paper's Fig. 4 (``recorder/assets/ridge2013_objects.yaml``, real sizes and
masses): four flat-surfaced boxes (``book`` lying flat, ``marshmallow_box``, ``cookie_packet``, ``biscuit_box``
standing) and one curved object (``yoghurt_bottle``, an upright cylinder), each placed at a seeded random
position and orientation inside the workspace and the camera's view (the variability model's placement).
The "human" is a fingertip: a small capsule, a weightless dynamic body driven through a six-axis PD drive
towards its targets, so the contact forces are physical. It pushes approximately straight, horizontally and
along the camera's viewing direction, through one of five contact regions of the object as seen from the
camera (``top``, ``bottom``, ``left``, ``right``, ``centre``), with human variability: speed profile, lateral
and vertical wobble, start and end jitter, aim error around the region. Pushes through the top of tall
objects topple them; off-centre pushes rotate them. Default session: 5 objects × 27 pushes = 135 trials
(the paper kept 134), objects interleaved and the contact regions cycling (trial ``i`` pushes object
``i mod 5`` through region ``(i // 5) mod 5``); ``--quick``: every object once at 320×240.

Rig (metres, table frame): a Kinect-like RGB-D camera at (-0.55, 0, 0.65) looking at (0.10, 0, 0), 45° down
onto the table, 57° horizontal field of view, depth registered to colour (one optical frame), with the
structured-light depth noise of the variability model. A Polhemus-Patriot-like electromagnetic tracker:
source on the table at its corner (-0.50, -0.45, 0) turned 40° about z, its frame x forward, y right, z
down (Polhemus' convention); the sensor sits at the fingertip's distal end (the centre of its rounded tip),
sampled at 60 Hz with the tracker noise of the variability model, in the source's own frame.

Topics, frames and rates (physics at 240 Hz; types without the ``/msg/`` of their full names; the camera's
frame is ``camera_color_optical_frame``):

| topic | type | rate | notes |
|---|---|---|---|
| ``/afford/trial`` | afford_msgs/TrialEvent | phase changes | trial_start, pre_capture, action_start, action_end, |
| | | | post_capture, trial_end; the parameters JSON on each |
| ``/tf_static`` | tf2_msgs/TFMessage | once, latched | ``world`` → ``table``, ``camera_color_optical_frame`` |
| ``/camera/color/image_raw`` | sensor_msgs/Image rgb8 | pre_capture, post_capture | 640×480 (--quick 320×240) |
| ``/camera/depth/image_raw`` | sensor_msgs/Image 16UC1 mm | pre_capture, post_capture | registered to colour, |
| | | | noisy, 0 = no return |
| ``/camera/color/camera_info`` | sensor_msgs/CameraInfo | with each capture | also valid for depth |
| ``/tracker/pose`` | geometry_msgs/PoseStamped | 60 Hz, action_start to action_end | sensor in ``tracker_source`` |
| ``/groundtruth/objects`` | afford_msgs/ObjectState | pre_capture, post_capture | object pose in ``world`` |
| ``/groundtruth/mask`` | sensor_msgs/Image mono8 | with each capture | 255 on the object |
| ``/groundtruth/contact`` | geometry_msgs/PointStamped | at action_start | where the push line meets the object, |
| | | | camera frame |
| ``/groundtruth/fingertip`` | geometry_msgs/PoseStamped | with ``/tracker/pose`` | true sensor pose, camera frame |
| ``/groundtruth/tracker_to_camera`` | geometry_msgs/TransformStamped | once, at trial_start | ``camera_color_optical_frame`` |
| | | | → ``tracker_source``: maps tracker coordinates into |
| | | | the camera frame |

The ``parameters_json`` of every trial's TrialEvent holds the object, ``push_region``, ``push_index``, the
seed, the variability draws (``variability``: placement, speed, wobble, jitter, aim error), the push line
(table frame), the object start pose and, from ``post_capture`` on, the ground-truth ``label`` with the pose
change it was derived from (``pose_change``: yaw and tilt in degrees, displacement in metres).

Labels from the object's pose change between pre_capture and post_capture: ``forward_topple`` when its up
axis tilted more than :data:`TOPPLE_DEG`; otherwise ``left_rotation`` / ``right_rotation`` when it turned
more than :data:`ROTATION_DEG` about the vertical, counter-clockwise / clockwise seen from above (its far
side swings to the pusher's left / right: a push right of centre turns it left); otherwise
``forward_translation``.

Calibration (``calibration.mcap`` in the session directory, beside the trials): the sensor held still at
:data:`CALIBRATION_POINTS` known workspace positions with a small bright marker sphere (radius
:data:`MARKER_RADIUS`, the sensor at its centre) on the fingertip. Per point a ``/tracker/pose`` burst
(:data:`CALIBRATION_SAMPLES` samples at 60 Hz) and then one colour, depth and camera_info frame, between
``/afford/trial`` events of phase ``calibration_point`` whose parameters hold ``point_index`` and the marker
radius; it has ``/tf_static`` and ``/groundtruth/tracker_to_camera`` as the trials do, and
``/groundtruth/marker`` (geometry_msgs/PointStamped, the marker centre in the camera frame) and
``/groundtruth/mask`` (the marker) per point.
"""
