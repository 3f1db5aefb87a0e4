<?xml version="1.0" encoding="utf-8"?>
<scene version="3.0.0">
    <!-- phongref setup 'whitted_min_weight': Hall and Greenberg's adaptive tree depth (1983): the corridor of whitted_mirrors with orange-tinted mirrors (kr = [0.6, 0.35, 0.04]) and min_weight = 0.05. Each reflection multiplies a ray's weight by kr, and the ray is dropped once its largest channel, 0.6^k, is below min_weight: after five reflections (0.6^6 = 0.047), long before max_depth = 12. A dropped ray brings nothing back (black), where one cut by max_depth returns the background (violet). -->
    <integrator type="classic">
        <rgb name="Ia" value="0.2, 0.2, 0.2" />
        <rgb name="background" value="0.45, 0.2, 0.55" />
        <boolean name="shadows" value="true" />
        <point name="eye" x="-1.2" y="0.3" z="1.2" />
        <boolean name="whitted" value="true" />
        <integer name="max_depth" value="12" />
        <float name="min_weight" value="0.05" />
        <vector name="fatt_light_0" x="1.0" y="0.0" z="0.0" />
        <boolean name="fatt_clamp_light_0" value="false" />
        <string name="bump_cells" value="object_2=2:2:2.0:20.0:1:0" />
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="70.0" />
        <string name="fov_axis" value="x" />
        <float name="near_clip" value="1e-05" />
        <float name="far_clip" value="100000000.0" />
        <transform name="to_world">
            <lookat origin="-1.2, 0.3, 1.2" target="1.5, -0.1, -0.7" up="0.0, 1.0, 0.0" />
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
    <bsdf type="classic_phong" id="mat_mirror">
        <rgb name="ki" value="0.0, 0.0, 0.0" />
        <float name="ka" value="0.0" />
        <float name="kd" value="0.05" />
        <float name="ks" value="0.0" />
        <float name="n" value="1.0" />
        <rgb name="Od" value="1.0, 1.0, 1.0" />
        <rgb name="Os" value="1.0, 1.0, 1.0" />
        <string name="lobe" value="phong" />
        <rgb name="kr" value="0.6, 0.35, 0.04" />
        <rgb name="kt" value="0.0, 0.0, 0.0" />
        <float name="ior" value="1.0" />
        <boolean name="fresnel" value="false" />
    </bsdf>
    <bsdf type="classic_phong" id="mat_ball">
        <rgb name="ki" value="0.0, 0.0, 0.0" />
        <float name="ka" value="0.3" />
        <float name="kd" value="0.6" />
        <float name="ks" value="0.4" />
        <float name="n" value="40.0" />
        <rgb name="Od" value="0.9, 0.9, 0.9" />
        <rgb name="Os" value="1.0, 1.0, 1.0" />
        <string name="lobe" value="phong" />
        <rgb name="kr" value="0.0, 0.0, 0.0" />
        <rgb name="kt" value="0.0, 0.0, 0.0" />
        <float name="ior" value="1.0" />
        <boolean name="fresnel" value="false" />
    </bsdf>
    <bsdf type="classic_phong" id="mat_floor">
        <rgb name="ki" value="0.0, 0.0, 0.0" />
        <float name="ka" value="0.3" />
        <float name="kd" value="0.6" />
        <float name="ks" value="0.0" />
        <float name="n" value="1.0" />
        <texture type="checkerboard" name="Od">
            <texture type="srgb" name="color0">
                <rgb name="color" value="0.9, 0.9, 0.9" />
                <boolean name="unbounded" value="true" />
            </texture>
            <texture type="srgb" name="color1">
                <rgb name="color" value="0.3, 0.3, 0.3" />
                <boolean name="unbounded" value="true" />
            </texture>
            <transform name="to_uv">
                <scale x="2.0" y="20.0" />
            </transform>
        </texture>
        <rgb name="Os" value="1.0, 1.0, 1.0" />
        <string name="lobe" value="phong" />
        <rgb name="kr" value="0.0, 0.0, 0.0" />
        <rgb name="kt" value="0.0, 0.0, 0.0" />
        <float name="ior" value="1.0" />
        <boolean name="fresnel" value="false" />
    </bsdf>
    <emitter type="point" id="light_0">
        <point name="position" x="0.0" y="3.0" z="3.0" />
        <rgb name="intensity" value="1.0, 1.0, 1.0" />
    </emitter>
    <shape type="rectangle" id="object_0">
        <transform name="to_world">
            <scale x="10.0" y="2.0" z="1.0" />
            <rotate x="0.0" y="1.0" z="0.0" angle="90.0" />
            <translate x="1.5" y="1.0" z="0.0" />
        </transform>
        <ref id="mat_mirror" name="bsdf" />
    </shape>
    <shape type="rectangle" id="object_1">
        <transform name="to_world">
            <scale x="10.0" y="2.0" z="1.0" />
            <rotate x="0.0" y="1.0" z="0.0" angle="-90.0" />
            <translate x="-1.5" y="1.0" z="0.0" />
        </transform>
        <ref id="mat_mirror" name="bsdf" />
    </shape>
    <shape type="rectangle" id="object_2">
        <transform name="to_world">
            <scale x="1.5" y="10.0" z="1.0" />
            <rotate x="1.0" y="0.0" z="0.0" angle="-90.0" />
            <translate x="0.0" y="-1.0" z="0.0" />
        </transform>
        <ref id="mat_floor" name="bsdf" />
    </shape>
    <shape type="sphere" id="object_3">
        <point name="center" x="0.0" y="0.0" z="-1.0" />
        <float name="radius" value="0.5" />
        <ref id="mat_ball" name="bsdf" />
    </shape>
</scene>
