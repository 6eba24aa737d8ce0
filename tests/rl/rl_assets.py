"""Asset paths and finger-slot names shared by the RL tests."""

ALLEGRO_URDF = "/work/shared/assets/hands/allegro_hand/allegro_hand_right.urdf"
# thumb, index, middle, ring, little (Allegro has no little finger)
ALLEGRO_TIPS = ("link_15.0_tip", "link_3.0_tip", "link_7.0_tip", "link_11.0_tip", None)
