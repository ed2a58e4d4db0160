import pytest

from dynmodel import _dims as D
from dynmodel.landmarks.mediapipe_regions import GROUP_REGION, GROUPS, mediapipe478_regions
from dynmodel.landmarks.schemes import scheme


def test_every_point_has_one_known_region():
    regions = mediapipe478_regions()
    assert len(regions) == 478 and set(regions) == set(D.REGIONS)
    names, regs = scheme("mediapipe478")
    assert regs == regions and names[0] == "mp_0"


def test_index_groups_give_their_region():
    regions = mediapipe478_regions()
    for group, indices in GROUPS.items():
        assert {regions[i] for i in indices} == {GROUP_REGION[group]}, group
    assert [regions[i] for i in range(468, 478)] == ["eyes"] * 10  # irises
    # a few well-known points: 13/14 inner lips, 1 nose tip, 152 chin, 33/263 eye corners, 105 brow
    assert (regions[13], regions[14], regions[1], regions[152], regions[33], regions[263], regions[105]) == \
        ("mouth", "mouth", "nose", "jaw", "eyes", "eyes", "brows")


def test_groups_agree_with_the_mediapipe_package():
    pytest.importorskip("mediapipe")
    try:
        from mediapipe.tasks.python.vision.face_landmarker import FaceLandmarksConnections as C
    except ImportError:
        pytest.skip("this mediapipe has no FaceLandmarksConnections")
    for group in ("lips", "left_eye", "right_eye", "left_eyebrow", "right_eyebrow", "face_oval", "nose"):
        points = set()
        for c in getattr(C, f"FACE_LANDMARKS_{group.upper()}"):
            points.update((c.start, c.end))
        assert points == set(GROUPS[group]), group
