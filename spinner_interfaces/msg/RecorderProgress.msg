# What the recorder has written so far, published on `recorder/progress` (when it changes, at most
# every 10 ms of wall time) by the recorder of a simulated run. The simulator holds its clock while it
# is more than its `recorder_window_s` ahead of `clock_written` (back-pressure: a simulated run loses
# no message, whatever the machine's load), and the run stops its nodes once the recorder has written
# everything (the drain).

# Node clock at publication (simulated time in a simulated run).
std_msgs/Header header
# The latest /clock message the recorder has written to the session (zero before the first).
builtin_interfaces/Time clock_written
# Every topic recorded so far, and the messages of each written to the session (the same order).
string[] topics
uint64[] written
# Messages received and not yet written; messages dropped so far (all topics).
uint64 queued
uint64 dropped
