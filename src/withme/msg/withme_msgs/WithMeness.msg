# withme: the with-me-ness of one person over the trailing window, after one image.
std_msgs/Header header  # stamp and frame_id of the image
string person           # the person's key, person_<n> (as in withme_msgs/Focus)
string phase            # the phase of the interaction now (empty: none)
float64 w               # with-me-ness in [0, 1] over the window; NaN: undefined
float64 d_w             # seconds with the expected focus in the window
float64 d_e             # seconds in the window where a focus was expected
float64 window          # length of the window, seconds
float64 w_expected      # probabilistic attention model: the expected W; NaN: undefined or
                        # another model
