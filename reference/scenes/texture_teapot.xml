<?xml version="1.0" encoding="utf-8"?>
<scene version="3.0.0">
    <!-- phongref setup 'texture_teapot': Textures: the Utah teapot with a wood bitmap (8-bit sRGB PNG, decoded per texel, bilinear, repeat) over each patch's uv, and a checkerboard kd on the floor. -->
    <integrator type="classic">
        <rgb name="Ia" value="0.25, 0.25, 0.25" />
        <rgb name="background" value="0.0, 0.0, 0.0" />
        <boolean name="shadows" value="false" />
        <point name="eye" x="0.3" y="2.2" z="6.0" />
        <vector name="fatt_light_0" x="1.0" y="0.0" z="0.0" />
        <boolean name="fatt_clamp_light_0" value="false" />
        <string name="bump_cells" value="object_1=2:2:6.0:6.0:1:0" />
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="40.0" />
        <string name="fov_axis" value="x" />
        <float name="near_clip" value="1e-05" />
        <float name="far_clip" value="100000000.0" />
        <transform name="to_world">
            <lookat origin="0.3, 2.2, 6.0" target="0.0, 0.4, 0.0" up="0.0, 1.0, 0.0" />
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
    <bsdf type="classic_phong" id="mat_wood">
        <rgb name="ki" value="0.0, 0.0, 0.0" />
        <float name="ka" value="0.3" />
        <float name="kd" value="0.7" />
        <float name="ks" value="0.3" />
        <float name="n" value="20.0" />
        <texture type="bitmap" name="Od">
            <string name="filename" value="texture_teapot.texture0.png" />
            <string name="filter_type" value="bilinear" />
            <string name="wrap_mode" value="repeat" />
            <transform name="to_uv">
                <scale x="1.0" y="1.0" />
            </transform>
        </texture>
        <rgb name="Os" value="1.0, 1.0, 1.0" />
        <string name="lobe" value="phong" />
    </bsdf>
    <bsdf type="classic_phong" id="mat_floor">
        <rgb name="ki" value="0.0, 0.0, 0.0" />
        <float name="ka" value="0.3" />
        <texture type="checkerboard" name="kd">
            <float name="color0" value="0.8" />
            <float name="color1" value="0.4" />
            <transform name="to_uv">
                <scale x="6.0" y="6.0" />
            </transform>
        </texture>
        <float name="ks" value="0.0" />
        <float name="n" value="1.0" />
        <rgb name="Od" value="0.5, 0.6, 0.8" />
        <rgb name="Os" value="1.0, 1.0, 1.0" />
        <string name="lobe" value="phong" />
    </bsdf>
    <emitter type="point" id="light_0">
        <point name="position" x="-3.0" y="5.0" z="4.0" />
        <rgb name="intensity" value="1.0, 1.0, 0.95" />
    </emitter>
    <shape type="ply" id="object_0">
        <string name="filename" value="texture_teapot.object_0.ply" />
        <boolean name="face_normals" value="false" />
        <ref id="mat_wood" name="bsdf" />
    </shape>
    <shape type="rectangle" id="object_1">
        <transform name="to_world">
            <scale x="4.0" y="4.0" z="4.0" />
            <rotate x="1.0" y="0.0" z="0.0" angle="-90.0" />
        </transform>
        <ref id="mat_floor" name="bsdf" />
    </shape>
</scene>
