# Before/after crops: crop.py before.png after.png x0 y0 w h scale out.png
import sys
import matplotlib.image as mpimg
import numpy as np
b, a = mpimg.imread(sys.argv[1]), mpimg.imread(sys.argv[2])
x0, y0, w, h, s = map(int, sys.argv[3:8])
def crop(img):
    c = img[y0:y0 + h, x0:x0 + w, :3]
    return np.kron(c, np.ones((s, s, 1)))
gap = np.ones((h * s, 4, 3))
mpimg.imsave(sys.argv[8], np.clip(np.concatenate([crop(b), gap, crop(a)], axis=1), 0, 1))
