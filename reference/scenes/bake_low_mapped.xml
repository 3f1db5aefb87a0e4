<?xml version="1.0" encoding="utf-8"?>
<scene version="3.0.0">
    <!-- phongref setup 'bake_low_mapped': Normal-map baking, 2 of 3: the low-poly sphere (960 triangles) with the normal map baked from bake_high (512 × 256 texels, 8-bit, in Mitsuba 3.9.1's per-face tangent frame). Away from the outline it shades like the 65 024-triangle original; the outline stays the low-poly polygon, which no normal map can change. -->
    <integrator type="classic">
        <rgb name="Ia" value="0.2, 0.2, 0.2" />
        <rgb name="background" value="0.0, 0.0, 0.0" />
        <boolean name="shadows" value="false" />
        <point name="eye" x="0.0" y="0.6" z="4.2" />
        <vector name="fatt_light_0" x="1.0" y="0.0" z="0.0" />
        <boolean name="fatt_clamp_light_0" value="false" />
        <string name="bump_bsdfs" value="mat_clay=mat_clay@92b64a22b8bd3b19" />
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="40.0" />
        <string name="fov_axis" value="x" />
        <float name="near_clip" value="1e-05" />
        <float name="far_clip" value="100000000.0" />
        <transform name="to_world">
            <lookat origin="0.0, 0.6, 4.2" target="0.0, 0.0, 0.0" up="0.0, 1.0, 0.0" />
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
    <bsdf type="normalmap" id="mat_clay">
        <bsdf type="classic_phong" name="nested">
            <rgb name="ki" value="0.0, 0.0, 0.0" />
            <float name="ka" value="0.25" />
            <float name="kd" value="0.65" />
            <float name="ks" value="0.35" />
            <float name="n" value="30.0" />
            <rgb name="Od" value="0.75, 0.55, 0.4" />
            <rgb name="Os" value="1.0, 1.0, 1.0" />
            <string name="lobe" value="phong" />
            <string name="phongref_token" value="mat_clay@92b64a22b8bd3b19" />
        </bsdf>
        <texture type="bitmap" name="normalmap">
            <string name="filename" value="bake_low_mapped.texture0.png" />
            <string name="filter_type" value="bilinear" />
            <string name="wrap_mode" value="repeat" />
            <transform name="to_uv">
                <scale x="1.0" y="1.0" />
            </transform>
            <boolean name="raw" value="true" />
        </texture>
        <boolean name="use_shadowing_function" value="false" />
        <boolean name="flip_invalid_normals" value="false" />
    </bsdf>
    <emitter type="point" id="light_0">
        <point name="position" x="-4.0" y="4.0" z="5.0" />
        <rgb name="intensity" value="1.0, 1.0, 1.0" />
    </emitter>
    <shape type="ply" id="object_0">
        <string name="filename" value="bake_low_mapped.object_0.ply" />
        <boolean name="face_normals" value="false" />
        <ref id="mat_clay" name="bsdf" />
    </shape>
</scene>
