# Acknowledges one ChannelBlock (lock-step replay: the next block is sent only after this).
std_msgs/Header header
# Topic of the acknowledged block (after remapping), e.g. /measured/sensors.
string topic
string run_id
uint64 seq
# Name of the acknowledging node.
string consumer
