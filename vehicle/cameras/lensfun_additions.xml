<lensdatabase version="1">
    <!-- Cameras of our recorded flights that lensfun's database (Debian liblensfun-data-v1 0.3.3)
         lacks, in lensfun's own format; vehicle/src/camera_database.cpp consults them only for a
         camera lensfun does not know. Each says where its crop factor comes from. -->
    <camera>
        <!-- The North American name of the camera lensfun lists as the Canon IXUS 220 HS
             (crop factor 5.58 there): seneca_a, seneca_c. -->
        <maker>Canon</maker>
        <model>Canon PowerShot ELPH 300 HS</model>
        <mount>canonIxus220HS</mount>
        <cropfactor>5.58</cropfactor>
    </camera>
    <camera>
        <!-- DJI Phantom 3 Advanced/Standard: DJI specifies f = 3.61 mm, 20 mm equivalent, so
             20 / 3.61 = 5.54 (lensfun has only its sibling FC300X, at 5.5): brighton_beach. -->
        <maker>DJI</maker>
        <model>FC300S</model>
        <mount>djiPhantom3FC300S</mount>
        <cropfactor>5.54</cropfactor>
    </camera>
</lensdatabase>
