"""The dimension, coordinate and variable names of every dynmodel dataset, defined once.

Every module imports its names from here; nothing spells ``"frame"`` by hand. The layout of
each dataset kind is declared in ``data_schema/`` and checked by :mod:`dynmodel.schema`.
"""

# dimensions
SEQUENCE = "sequence"  #: one recording (utterance)
FRAME = "frame"  #: a video frame index of a sequence
LANDMARK = "landmark"  #: a facial point
AXIS = "axis"  #: x, y (and z where a tracker gives it)
MODE = "mode"  #: a model parameter, numbered 1..n as PCA modes usually are
REF_FRAME = "ref_frame"  #: a frame of the common time base
DYNAMICS_MODE = "dynamics_mode"  #: a mode of the statistical model of dynamics, numbered 1..n
STEP = "step"  #: a cell of a warping path, in order from (0, 0)
PEER = "peer"  #: the second sequence of a pair, in a (sequence, peer) matrix of pairwise costs
EDGE = "edge"  #: one edge of a sparse alignment graph (its two sequences: coordinates edge_sequence, edge_peer)

# coordinates
SPEAKER = "speaker"
UTTERANCE = "utterance"
SOURCE = "source"
TIME = "time"
LANDMARK_NAME = "landmark_name"
REGION = "region"

# common variables
N_FRAMES = "n_frames"  #: (sequence,) number of real (unpadded) frames
VALID = "valid"  #: (sequence, frame) False where a detection is missing or the frame is padding
FRAME_RATE = "frame_rate"  #: (sequence,) frames per second, only where sequences differ (else attrs["fps"])

REGIONS = ("jaw", "brows", "nose", "eyes", "mouth")
