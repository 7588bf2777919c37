# Outcome of a service call. Every L3 service response carries one; a failed request
# never crashes the node, it answers with a non-OK code and a message naming the problem.
uint8 OK=0
uint8 INVALID_ARGUMENT=1
uint8 NOT_FOUND=2
uint8 FAILED_PRECONDITION=3
uint8 UNAVAILABLE=4
uint8 INTERNAL=5
uint8 code
string message
