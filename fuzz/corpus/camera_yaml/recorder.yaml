# Pinhole intrinsics of the navigation camera, pixels; (0,0) is the centre of the top-left
# pixel. Written by aeroasis FlightRecorder.
width_px: 640
height_px: 480
fx_px: 554.256258
fy_px: 554.256258
cx_px: 319.500000
cy_px: 239.500000
