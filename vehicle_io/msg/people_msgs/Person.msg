# people_msgs/msg/Person (wg-perception/people): a tracked person with its velocity, used by nav2's social layers
string name
geometry_msgs/Point position
geometry_msgs/Point velocity
float64 reliability
string[] tagnames
string[] tags
