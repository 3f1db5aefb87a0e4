<?xml version="1.0" encoding="utf-8"?>
<scene version="3.0.0">
    <!-- phongref setup 'whitted_refraction': Refraction: a checkerboard seen through a solid glass ball (ior 1.5, exact Fresnel) — the board is inverted and magnified, as a lens does — beside a mirror ball that shows the same board reflected. -->
    <integrator type="classic">
        <rgb name="Ia" value="0.15, 0.15, 0.15" />
        <rgb name="background" value="0.2, 0.3, 0.5" />
        <boolean name="shadows" value="true" />
        <point name="eye" x="0.0" y="1.2" z="5.0" />
        <boolean name="whitted" value="true" />
        <integer name="max_depth" value="5" />
        <float name="min_weight" value="0.0" />
        <vector name="fatt_light_0" x="1.0" y="0.0" z="0.0" />
        <boolean name="fatt_clamp_light_0" value="false" />
        <string name="bump_cells" value="object_0=2:2:8.0:8.0:1:0" />
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="45.0" />
        <string name="fov_axis" value="x" />
        <float name="near_clip" value="1e-05" />
        <float name="far_clip" value="100000000.0" />
        <transform name="to_world">
            <lookat origin="0.0, 1.2, 5.0" target="0.0, 0.6, 0.0" up="0.0, 1.0, 0.0" />
        </transform>
        <film type="hdrfilm">
            <integer name="width" value="128" />
            <integer name="height" value="96" />
            <string name="pixel_format" value="rgb" />
            <string name="component_format" value="float32" />
            <rfilter type="box" />
        </film>
        <sampler type="stratified">
            <integer name="sample_count" value="4" />
            <boolean name="jitter" value="false" />
        </sampler>
    </sensor>
    <bsdf type="classic_phong" id="mat_floor">
        <rgb name="ki" value="0.0, 0.0, 0.0" />
        <float name="ka" value="0.3" />
        <float name="kd" value="0.7" />
        <float name="ks" value="0.0" />
        <float name="n" value="1.0" />
        <texture type="checkerboard" name="Od">
            <texture type="srgb" name="color0">
                <rgb name="color" value="0.9, 0.9, 0.1" />
                <boolean name="unbounded" value="true" />
            </texture>
            <texture type="srgb" name="color1">
                <rgb name="color" value="0.8, 0.1, 0.1" />
                <boolean name="unbounded" value="true" />
            </texture>
            <transform name="to_uv">
                <scale x="8.0" y="8.0" />
            </transform>
        </texture>
        <rgb name="Os" value="1.0, 1.0, 1.0" />
        <string name="lobe" value="phong" />
        <rgb name="kr" value="0.0, 0.0, 0.0" />
        <rgb name="kt" value="0.0, 0.0, 0.0" />
        <float name="ior" value="1.0" />
        <boolean name="fresnel" value="false" />
    </bsdf>
    <bsdf type="classic_phong" id="mat_glass">
        <rgb name="ki" value="0.0, 0.0, 0.0" />
        <float name="ka" value="0.0" />
        <float name="kd" value="0.0" />
        <float name="ks" value="0.5" />
        <float name="n" value="60.0" />
        <rgb name="Od" value="1.0, 1.0, 1.0" />
        <rgb name="Os" value="1.0, 1.0, 1.0" />
        <string name="lobe" value="phong" />
        <rgb name="kr" value="0.0, 0.0, 0.0" />
        <rgb name="kt" value="0.0, 0.0, 0.0" />
        <float name="ior" value="1.5" />
        <boolean name="fresnel" value="true" />
    </bsdf>
    <bsdf type="classic_phong" id="mat_mirror">
        <rgb name="ki" value="0.0, 0.0, 0.0" />
        <float name="ka" value="0.0" />
        <float name="kd" value="0.05" />
        <float name="ks" value="0.6" />
        <float name="n" value="80.0" />
        <rgb name="Od" value="1.0, 1.0, 1.0" />
        <rgb name="Os" value="1.0, 1.0, 1.0" />
        <string name="lobe" value="phong" />
        <rgb name="kr" value="0.85, 0.85, 0.85" />
        <rgb name="kt" value="0.0, 0.0, 0.0" />
        <float name="ior" value="1.0" />
        <boolean name="fresnel" value="false" />
    </bsdf>
    <emitter type="point" id="light_0">
        <point name="position" x="-3.0" y="5.0" z="4.0" />
        <rgb name="intensity" value="1.0, 1.0, 1.0" />
    </emitter>
    <shape type="rectangle" id="object_0">
        <transform name="to_world">
            <scale x="4.0" y="4.0" z="4.0" />
            <rotate x="1.0" y="0.0" z="0.0" angle="-90.0" />
        </transform>
        <ref id="mat_floor" name="bsdf" />
    </shape>
    <shape type="sphere" id="object_1">
        <point name="center" x="-0.7" y="0.8" z="0.5" />
        <float name="radius" value="0.8" />
        <ref id="mat_glass" name="bsdf" />
    </shape>
    <shape type="sphere" id="object_2">
        <point name="center" x="1.1" y="0.7" z="-0.6" />
        <float name="radius" value="0.7" />
        <ref id="mat_mirror" name="bsdf" />
    </shape>
</scene>
