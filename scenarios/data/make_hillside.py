"""Writes hillside.tif, the DEM of scenarios/dem-hillside.toml, as GIS tools write one.

GDAL (through rasterio: `pip install rasterio`, GDAL 3.10.3 in rasterio 1.4.4) writes a
float32 GeoTIFF in UTM zone 33N (metres), LZW with the floating-point predictor, 16 x 16
tiles: 81 x 81 nodes 0.1 m apart (8 m x 8 m). Heights: a 2 % slope rising to the north and a
hill 0.12 m high (Gaussian, sigma 0.5 m) on the circle's west side, at (-2, 0) of the grid's
centred frame. Deterministic: the same file byte for byte on every run.
"""
import os
import sys

import numpy as np
import rasterio
from rasterio.transform import from_origin

os.environ["GDAL_PAM_ENABLED"] = "NO"
n, cell = 81, 0.1
half = (n - 1) * cell / 2
# Row 0 is the north edge: y runs from +half down to -half.
y = half - cell * np.arange(n)[:, None]
x = -half + cell * np.arange(n)[None, :]
z = 0.02 * y + 0.12 * np.exp(-((x + 2.0) ** 2 + y**2) / (2 * 0.5**2))
out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "hillside.tif")
with rasterio.open(
    out,
    "w",
    driver="GTiff",
    width=n,
    height=n,
    count=1,
    dtype="float32",
    crs="EPSG:32633",
    transform=from_origin(500000.0, 5000008.0, cell, cell),
    compress="lzw",
    predictor=3,
    tiled=True,
    blockxsize=16,
    blockysize=16,
) as ds:
    ds.write(z.astype(np.float32), 1)
