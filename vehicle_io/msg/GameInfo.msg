# pod2_msgs/msg/GameInfo: one Sequential Chicken decision of the pod's ChickenSpeedModulator.
# Player 1 is the vehicle, player 2 the pedestrian.
std_msgs/Header header
bool game_played
bool yielding
int32 player1discrete
int32 player2discrete
float64 player1yieldprob
float64 player2yieldprob
geometry_msgs/Pose player1_pose
geometry_msgs/Pose player2_pose
