# A small recognition trial on the shared data (../shared/data, see its PROVENANCE.md):
#
#   seeknav recog-trial examples/recog_trial/shared_data.yaml --out recog-out
#
# Image paths start from data_root: the SEEKNAV_DATA environment variable, or, when it is not
# set, the shared data folder found next to the checkout (seeknav.data.data_root()).
name: shared-data
data_root: ${SEEKNAV_DATA}
objects:
  - name: box
    train: [images/opencv_samples/box.png]
  - name: graf
    train: [images/oxford_affine/graf/img1.ppm]
scenes:
  - name: box_in_scene
    image: images/opencv_samples/box_in_scene.png
    objects:
      # corners of box.png (clockwise from its top-left) picked by hand on the scene and checked
      # by drawing them over it (the same outline as benchmarks/homography.py's BOX_TRUE_OUTLINE)
      box: [[118, 161], [284, 175], [267, 297], [88, 273]]
      graf: absent
  - name: graf_img3
    image: images/oxford_affine/graf/img3.ppm
    objects:
      # img1's outer pixel edges [[-0.5, -0.5], [799.5, -0.5], [799.5, 639.5], [-0.5, 639.5]]
      # mapped by the ground-truth homography oxford_affine/graf/H1to3p (it leaves the frame)
      graf: [[225.48, -77.69], [654.37, 148.67], [508.08, 661.77], [34.25, 576.94]]
      box: absent
