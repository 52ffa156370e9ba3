# The human force the model predicts over its horizon.

# stamp: the stamp of the newest input the prediction used.
std_msgs/Header header
# Time between horizon steps, s (0.1 for the PIA model).
float32 dt_s
# Number of steps predicted (10 for the PIA model).
uint32 horizon
# Predicted human force at frame C, N, one value per horizon step.
float32[] force_x
float32[] force_y
# Predicted velocities, m/s and rad/s, one per horizon step; empty when the
# model does not predict velocities.
float32[] velocity_linear
float32[] velocity_angular
# Which model (and weights) made the prediction.
string model_id
# How long the inference took, ms.
float32 inference_time_ms
# The covariance of the predicted force at each horizon step, N^2 (a Gaussian
# per step around force_x/force_y: [[xx, xy], [xy, yy]], positive definite,
# calibrated so that its 90 % region holds 90 % of held-out volunteers' forces,
# then per robot online: scaled by what this robot's own recent forces showed,
# so that its 90 % region holds 90 % of this partner's); empty when the model
# gives none. (Added after `inference_time_ms`: a message
# recorded without them reads as empty.)
float32[] covariance_xx
float32[] covariance_xy
float32[] covariance_yy
