<?xml version="1.0" encoding="utf-8"?>
<scene version="3.0.0">
    <!-- phongref setup 'whitted_1980': Whitted 1980: a hollow glass ball (two concentric spheres, radii 1.0 and 0.96, index 1.4: the inner sphere's ior is 1/1.4, air inside glass) and a half-mirror metal ball over a checkerboard, after NVIDIA's optixWhitted re-creation (Whitted confirmed the hollow shell). Whitted's model: the local terms with shadow rays (blocked by the glass too, as Whitted did), plus kr·I_r and kt·I_t, to depth 5. -->
    <integrator type="classic">
        <rgb name="Ia" value="0.1, 0.1, 0.1" />
        <rgb name="background" value="0.34, 0.55, 0.85" />
        <boolean name="shadows" value="true" />
        <point name="eye" x="8.0" y="2.0" z="-4.0" />
        <boolean name="whitted" value="true" />
        <integer name="max_depth" value="5" />
        <float name="min_weight" value="0.0" />
        <vector name="fatt_light_0" x="1.0" y="0.0" z="0.0" />
        <boolean name="fatt_clamp_light_0" value="false" />
        <string name="bump_cells" value="object_0=2:2:12.0:12.0:1:0" />
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="75.2" />
        <string name="fov_axis" value="x" />
        <float name="near_clip" value="1e-05" />
        <float name="far_clip" value="100000000.0" />
        <transform name="to_world">
            <lookat origin="8.0, 2.0, -4.0" target="3.0, 1.6, -3.6" up="0.0, 1.0, 0.0" />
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
    <bsdf type="classic_phong" id="mat_checker">
        <rgb name="ki" value="0.0, 0.0, 0.0" />
        <float name="ka" value="0.3" />
        <float name="kd" value="0.7" />
        <float name="ks" value="0.0" />
        <float name="n" value="1.0" />
        <texture type="checkerboard" name="Od">
            <texture type="srgb" name="color0">
                <rgb name="color" value="0.8, 0.3, 0.15" />
                <boolean name="unbounded" value="true" />
            </texture>
            <texture type="srgb" name="color1">
                <rgb name="color" value="0.9, 0.85, 0.05" />
                <boolean name="unbounded" value="true" />
            </texture>
            <transform name="to_uv">
                <scale x="12.0" y="12.0" />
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
        <float name="ks" value="0.4" />
        <float name="n" value="120.0" />
        <rgb name="Od" value="1.0, 1.0, 1.0" />
        <rgb name="Os" value="1.0, 1.0, 1.0" />
        <string name="lobe" value="phong" />
        <rgb name="kr" value="0.1, 0.1, 0.1" />
        <rgb name="kt" value="0.9, 0.9, 0.9" />
        <float name="ior" value="1.4" />
        <boolean name="fresnel" value="false" />
    </bsdf>
    <bsdf type="classic_phong" id="mat_air_inside_glass">
        <rgb name="ki" value="0.0, 0.0, 0.0" />
        <float name="ka" value="0.0" />
        <float name="kd" value="0.0" />
        <float name="ks" value="0.0" />
        <float name="n" value="1.0" />
        <rgb name="Od" value="1.0, 1.0, 1.0" />
        <rgb name="Os" value="1.0, 1.0, 1.0" />
        <string name="lobe" value="phong" />
        <rgb name="kr" value="0.1, 0.1, 0.1" />
        <rgb name="kt" value="0.9, 0.9, 0.9" />
        <float name="ior" value="0.7142857142857143" />
        <boolean name="fresnel" value="false" />
    </bsdf>
    <bsdf type="classic_phong" id="mat_metal">
        <rgb name="ki" value="0.0, 0.0, 0.0" />
        <float name="ka" value="0.2" />
        <float name="kd" value="0.3" />
        <float name="ks" value="0.6" />
        <float name="n" value="64.0" />
        <rgb name="Od" value="0.7, 0.7, 0.7" />
        <rgb name="Os" value="1.0, 1.0, 1.0" />
        <string name="lobe" value="phong" />
        <rgb name="kr" value="0.5, 0.5, 0.5" />
        <rgb name="kt" value="0.0, 0.0, 0.0" />
        <float name="ior" value="1.0" />
        <boolean name="fresnel" value="false" />
    </bsdf>
    <emitter type="point" id="light_0">
        <point name="position" x="60.0" y="40.0" z="0.0" />
        <rgb name="intensity" value="1.0, 1.0, 1.0" />
    </emitter>
    <shape type="rectangle" id="object_0">
        <transform name="to_world">
            <scale x="10.0" y="10.0" z="10.0" />
            <rotate x="1.0" y="0.0" z="0.0" angle="-90.0" />
            <translate x="0.0" y="0.0" z="-3.0" />
        </transform>
        <ref id="mat_checker" name="bsdf" />
    </shape>
    <shape type="sphere" id="object_1">
        <point name="center" x="4.0" y="2.3" z="-4.0" />
        <float name="radius" value="1.0" />
        <ref id="mat_glass" name="bsdf" />
    </shape>
    <shape type="sphere" id="object_2">
        <point name="center" x="4.0" y="2.3" z="-4.0" />
        <float name="radius" value="0.96" />
        <ref id="mat_air_inside_glass" name="bsdf" />
    </shape>
    <shape type="sphere" id="object_3">
        <point name="center" x="2.0" y="1.5" z="-2.5" />
        <float name="radius" value="1.0" />
        <ref id="mat_metal" name="bsdf" />
    </shape>
</scene>
