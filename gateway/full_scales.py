"""The board's chips' full scales: the ranges each can be set to, smallest first (the datasheets;
firmware/PROTOCOL.md SET_FS). The one home of these figures: the board settings check against them
(`device/settings.py`), a reading is judged possible against the largest (`sample.py`), and the
BROAD chain benchmark picks from them.

- LSM303DLHC accelerometer: +-2/4/8/16 g.
- L3GD20H gyro: +-245/500/2000 dps (an L3GD20's 250 dps counts as 245).
- LSM303DLHC magnetometer (its gain settings): +-1.3/1.9/2.5/4.0/4.7/5.6/8.1 gauss.
"""

ACCEL_FS_G = (2, 4, 8, 16)
GYRO_FS_DPS = (245, 500, 2000)
MAG_FS_GAUSS = (1.3, 1.9, 2.5, 4.0, 4.7, 5.6, 8.1)
