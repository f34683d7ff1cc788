# withme: the focus of attention of one person in one image.
std_msgs/Header header  # stamp and frame_id of the image
string person           # the person's key, person_<n> as in the session folder's tables;
                        # their face: /humans/persons/<person>/face_id (REP-155)
bool known              # false: no face of this person in the image (focus unknown)
string[] targets        # the study targets in focus, nearest the axis of attention first;
                        # empty with known = true: "other" (no target)
string[] scene_targets  # the scene targets in the field of attention, nearest the axis first
float32[] angles        # degrees: angle of each scene target to the axis of attention
string[] probability_targets  # probabilistic attention model: the targets ("none" = no
float32[] probabilities       # target) and their probabilities; empty for the other models
