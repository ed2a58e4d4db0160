"""Facial region of each of the 478 points of MediaPipe's face mesh (Face Landmarker).

The mesh's own index groups (the contour connections MediaPipe ships as
``FaceLandmarksConnections``: lips, eyes, irises, eyebrows, face oval, nose) give 234 of the
points a region directly: lips -> ``mouth``; eyes and irises (468-477, centres included) ->
``eyes``; eyebrows -> ``brows``; face oval -> ``jaw`` (it plays the part of dlib's jaw line);
nose -> ``nose``. The other 244 points (cheeks, forehead, chin, the inner mesh) belong to none of
those groups; each is given the region of the nearest grouped point in the mean MediaPipe mesh of
the eleven GRID clips (825 frames, each centred and scaled to unit size), listed in ``_NEAREST``.

Examples
--------
>>> from dynmodel.landmarks.mediapipe_regions import mediapipe478_regions, GROUPS
>>> regions = mediapipe478_regions()
>>> len(regions), regions[13], regions[1], regions[468], regions[152]
(478, 'mouth', 'nose', 'eyes', 'jaw')
>>> sorted(GROUPS)[:3]
['face_oval', 'left_eye', 'left_eyebrow']
"""

from __future__ import annotations

from .. import _dims as D

__all__ = ["mediapipe478_regions", "GROUPS", "GROUP_REGION"]

N_POINTS = 478

#: MediaPipe's index groups (from the contour connections of the face mesh)
GROUPS = {
    'lips': (
        0, 13, 14, 17, 37, 39, 40, 61, 78, 80, 81, 82, 84, 87, 88, 91, 95, 146, 178, 181,
        185, 191, 267, 269, 270, 291, 308, 310, 311, 312, 314, 317, 318, 321, 324, 375, 402,
        405, 409, 415,
    ),
    'left_eye': (
        249, 263, 362, 373, 374, 380, 381, 382, 384, 385, 386, 387, 388, 390, 398, 466,
    ),
    'right_eye': (
        7, 33, 133, 144, 145, 153, 154, 155, 157, 158, 159, 160, 161, 163, 173, 246,
    ),
    'left_iris': (
        473, 474, 475, 476, 477,
    ),
    'right_iris': (
        468, 469, 470, 471, 472,
    ),
    'left_eyebrow': (
        276, 282, 283, 285, 293, 295, 296, 300, 334, 336,
    ),
    'right_eyebrow': (
        46, 52, 53, 55, 63, 65, 66, 70, 105, 107,
    ),
    'face_oval': (
        10, 21, 54, 58, 67, 93, 103, 109, 127, 132, 136, 148, 149, 150, 152, 162, 172, 176,
        234, 251, 284, 288, 297, 323, 332, 338, 356, 361, 365, 377, 378, 379, 389, 397, 400,
        454,
    ),
    'nose': (
        1, 2, 4, 5, 6, 19, 45, 48, 64, 94, 97, 98, 115, 168, 195, 197, 220, 275, 278, 294,
        326, 327, 344, 440,
    ),
}
#: points in no group, by the region of their nearest grouped point (see the module docstring)
_NEAREST = {
    'jaw': (
        32, 34, 69, 108, 135, 137, 138, 139, 140, 147, 151, 169, 170, 171, 175, 177, 192,
        199, 208, 210, 211, 213, 215, 227, 262, 264, 299, 337, 364, 366, 367, 368, 369, 376,
        394, 395, 396, 401, 416, 428, 430, 431, 433, 435, 447,
    ),
    'brows': (
        9, 68, 71, 104, 124, 156, 222, 223, 224, 225, 298, 301, 333, 353, 383, 442, 443,
        444, 445,
    ),
    'nose': (
        3, 8, 20, 36, 44, 49, 51, 59, 60, 75, 79, 99, 102, 122, 125, 126, 129, 131, 134,
        141, 142, 164, 165, 166, 167, 174, 188, 193, 196, 198, 203, 205, 206, 209, 217, 218,
        219, 235, 236, 237, 238, 239, 240, 241, 242, 248, 250, 266, 274, 279, 281, 289, 290,
        305, 309, 328, 331, 351, 354, 355, 358, 360, 363, 370, 371, 391, 392, 393, 399, 412,
        417, 419, 420, 423, 425, 426, 429, 437, 438, 439, 455, 456, 457, 458, 459, 460, 461,
        462,
    ),
    'eyes': (
        22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 35, 47, 50, 56, 100, 101, 110, 111, 112,
        113, 114, 116, 117, 118, 119, 120, 121, 123, 128, 130, 143, 189, 190, 221, 226, 228,
        229, 230, 231, 232, 233, 243, 244, 245, 247, 252, 253, 254, 255, 256, 257, 258, 259,
        260, 261, 265, 277, 280, 286, 329, 330, 339, 340, 341, 342, 343, 345, 346, 347, 348,
        349, 350, 352, 357, 359, 372, 413, 414, 441, 446, 448, 449, 450, 451, 452, 453, 463,
        464, 465, 467,
    ),
    'mouth': (
        11, 12, 15, 16, 18, 38, 41, 42, 43, 57, 62, 72, 73, 74, 76, 77, 83, 85, 86, 89, 90,
        92, 96, 106, 179, 180, 182, 183, 184, 186, 187, 194, 200, 201, 202, 204, 207, 212,
        214, 216, 268, 271, 272, 273, 287, 292, 302, 303, 304, 306, 307, 313, 315, 316, 319,
        320, 322, 325, 335, 403, 404, 406, 407, 408, 410, 411, 418, 421, 422, 424, 427, 432,
        434, 436,
    ),
}

#: the region each index group belongs to
GROUP_REGION = {
    "lips": "mouth",
    "left_eye": "eyes",
    "right_eye": "eyes",
    "left_iris": "eyes",
    "right_iris": "eyes",
    "left_eyebrow": "brows",
    "right_eyebrow": "brows",
    "face_oval": "jaw",
    "nose": "nose",
}


def mediapipe478_regions() -> list[str]:
    """Return the region (one of ``dynmodel._dims.REGIONS``) of each of the 478 points."""
    regions = [""] * N_POINTS
    for group, indices in GROUPS.items():
        for i in indices:
            regions[i] = GROUP_REGION[group]
    for region, indices in _NEAREST.items():
        for i in indices:
            regions[i] = region
    missing = [i for i, r in enumerate(regions) if r not in D.REGIONS]
    if missing:  # pragma: no cover - guards the tables above
        raise RuntimeError(f"MediaPipe points without a region: {missing}")
    return regions
