# The robot asks the person what they intend: what a display or a voice on the
# handle shows. The answer is a ButtonCommand whose in_reply_to is this id.

# stamp: when the request was made.
std_msgs/Header header
# Unique per robot and run, counting from 1 (0 is a press that answers nothing).
uint32 id
# The question, for a person, e.g. "Which way: left or right?".
string question
# The answers, each a button name (ButtonCommand constants, lower case:
# "left", "middle", "right", ...): the press of that button is that answer.
string[] options
# How long the robot waits for an answer, s; after it the request has lapsed and
# the robot goes on with what it predicts.
float32 deadline_s
