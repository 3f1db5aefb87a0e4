<?xml version="1.0" encoding="utf-8"?>
<scene version="3.0.0">
    <!-- phongref setup 'whitted_tir': Total internal reflection: a 45°–90°–45° glass prism (ior 1.5, critical angle 41.8°). Rays entering its leg face meet the hypotenuse at about 45°, beyond the critical angle: everything is reflected, so the leg face shows the checkerboard below the prism (a periscope) and no refracted ray leaves the hypotenuse there. -->
    <integrator type="classic">
        <rgb name="Ia" value="0.15, 0.15, 0.15" />
        <rgb name="background" value="0.3, 0.45, 0.7" />
        <boolean name="shadows" value="true" />
        <point name="eye" x="-6.0" y="1.0" z="2.5" />
        <boolean name="whitted" value="true" />
        <integer name="max_depth" value="6" />
        <float name="min_weight" value="0.0" />
        <vector name="fatt_light_0" x="1.0" y="0.0" z="0.0" />
        <boolean name="fatt_clamp_light_0" value="false" />
        <string name="bump_cells" value="object_0=2:2:10.0:10.0:1:0" />
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="45.0" />
        <string name="fov_axis" value="x" />
        <float name="near_clip" value="1e-05" />
        <float name="far_clip" value="100000000.0" />
        <transform name="to_world">
            <lookat origin="-6.0, 1.0, 2.5" target="0.0, -0.4, 0.0" up="0.0, 1.0, 0.0" />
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
        <float name="ka" value="0.4" />
        <float name="kd" value="0.6" />
        <float name="ks" value="0.0" />
        <float name="n" value="1.0" />
        <texture type="checkerboard" name="Od">
            <texture type="srgb" name="color0">
                <rgb name="color" value="0.85, 0.2, 0.1" />
                <boolean name="unbounded" value="true" />
            </texture>
            <texture type="srgb" name="color1">
                <rgb name="color" value="0.95, 0.9, 0.2" />
                <boolean name="unbounded" value="true" />
            </texture>
            <transform name="to_uv">
                <scale x="10.0" y="10.0" />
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
        <float name="ks" value="0.3" />
        <float name="n" value="100.0" />
        <rgb name="Od" value="1.0, 1.0, 1.0" />
        <rgb name="Os" value="1.0, 1.0, 1.0" />
        <string name="lobe" value="phong" />
        <rgb name="kr" value="0.0, 0.0, 0.0" />
        <rgb name="kt" value="0.0, 0.0, 0.0" />
        <float name="ior" value="1.5" />
        <boolean name="fresnel" value="true" />
    </bsdf>
    <emitter type="point" id="light_0">
        <point name="position" x="-4.0" y="6.0" z="6.0" />
        <rgb name="intensity" value="1.0, 1.0, 1.0" />
    </emitter>
    <shape type="rectangle" id="object_0">
        <transform name="to_world">
            <scale x="8.0" y="8.0" z="8.0" />
            <rotate x="1.0" y="0.0" z="0.0" angle="-90.0" />
            <translate x="0.0" y="-1.5" z="0.0" />
        </transform>
        <ref id="mat_checker" name="bsdf" />
    </shape>
    <shape type="ply" id="object_1">
        <string name="filename" value="whitted_tir.object_1.ply" />
        <boolean name="face_normals" value="false" />
        <ref id="mat_glass" name="bsdf" />
    </shape>
</scene>
