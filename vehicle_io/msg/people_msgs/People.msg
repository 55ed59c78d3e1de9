# people_msgs/msg/People (wg-perception/people)
std_msgs/Header header
Person[] people
