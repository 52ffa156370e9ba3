# Metadata of one experiment run (one per recording, repeated while it lasts).

string OUTCOME_GOAL=goal
string OUTCOME_COLLISION=collision
string OUTCOME_TIMEOUT=timeout

std_msgs/Header header
# Scenario name.
string scenario
# Pseudonymous volunteer id.
string volunteer
# Experimental condition.
string condition
# Seed of the run's random number generators.
uint64 seed
# Empty while running; one of the OUTCOME_* constants at the end.
string outcome
# Duration of the run so far, s.
float64 duration_s
# The full configuration of the run, as JSON.
string config_json
