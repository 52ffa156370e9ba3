# A press of one of the buttons on the carried object's handle (or the same
# command from another source, such as a keyboard or a test script).

uint8 TAKE_CONTROL=0
uint8 NOT_THIS_PATH=1
uint8 CHANGE_CONFIGURATION=2
uint8 LEFT=3
uint8 MIDDLE=4
uint8 RIGHT=5

# stamp: when the button was pressed.
std_msgs/Header header
# One of the constants above.
uint8 command
# How long the command stays valid, s (0 = use the controller's default).
float32 validity_s
# Where the command came from, e.g. "handle".
string source
# The IntentionRequest.id this press answers; 0 when unsolicited. (Added after
# `source`: a message recorded without it reads as 0.)
uint32 in_reply_to
