# The parts seen in one stereo pair.
# header.stamp: the capture time of the images; header.frame_id: the base frame (base_link).
Header header
Part[] parts
float64[4] table_plane          # the table, n . x + d = 0 with n up (a, b, c, d); all zero: not known
