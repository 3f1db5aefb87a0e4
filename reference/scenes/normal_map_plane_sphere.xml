<?xml version="1.0" encoding="utf-8"?>
<scene version="3.0.0">
    <!-- phongref setup 'normal_map_plane_sphere': Tangent-space normal maps: one map (noise_normal.png, baked by 'phongref bake' from a displaced 131 072-triangle grid) on the floor (tiled 3 × 3) and the sphere (4 × 2), decoded in Mitsuba 3.9.1's frame: s along dp/du, t = n × s. -->
    <integrator type="classic">
        <rgb name="Ia" value="0.25, 0.25, 0.25" />
        <rgb name="background" value="0.0, 0.0, 0.0" />
        <boolean name="shadows" value="true" />
        <point name="eye" x="0.0123" y="2.0" z="6.0" />
        <vector name="fatt_light_0" x="1.0" y="0.0" z="0.0" />
        <boolean name="fatt_clamp_light_0" value="false" />
        <string name="bump_bsdfs" value="mat_rough_floor=mat_rough_floor@6036635c121628e6,mat_rough_ball=mat_rough_ball@1803c0cc37d2bf9b" />
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="40.0" />
        <string name="fov_axis" value="x" />
        <float name="near_clip" value="1e-05" />
        <float name="far_clip" value="100000000.0" />
        <transform name="to_world">
            <lookat origin="0.0123, 2.0, 6.0" target="0.0123, 0.5, 0.0" up="0.0, 1.0, 0.0" />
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
    <bsdf type="normalmap" id="mat_rough_floor">
        <bsdf type="classic_phong" name="nested">
            <rgb name="ki" value="0.0, 0.0, 0.0" />
            <float name="ka" value="0.3" />
            <float name="kd" value="0.7" />
            <float name="ks" value="0.0" />
            <float name="n" value="1.0" />
            <rgb name="Od" value="0.55, 0.6, 0.7" />
            <rgb name="Os" value="1.0, 1.0, 1.0" />
            <string name="lobe" value="phong" />
            <string name="phongref_token" value="mat_rough_floor@6036635c121628e6" />
        </bsdf>
        <texture type="bitmap" name="normalmap">
            <string name="filename" value="normal_map_plane_sphere.texture0.png" />
            <string name="filter_type" value="bilinear" />
            <string name="wrap_mode" value="repeat" />
            <transform name="to_uv">
                <scale x="3.0" y="3.0" />
            </transform>
            <boolean name="raw" value="true" />
        </texture>
        <boolean name="use_shadowing_function" value="false" />
        <boolean name="flip_invalid_normals" value="false" />
    </bsdf>
    <bsdf type="normalmap" id="mat_rough_ball">
        <bsdf type="classic_phong" name="nested">
            <rgb name="ki" value="0.0, 0.0, 0.0" />
            <float name="ka" value="0.2" />
            <float name="kd" value="0.6" />
            <float name="ks" value="0.5" />
            <float name="n" value="40.0" />
            <rgb name="Od" value="0.8, 0.35, 0.2" />
            <rgb name="Os" value="1.0, 1.0, 1.0" />
            <string name="lobe" value="phong" />
            <string name="phongref_token" value="mat_rough_ball@1803c0cc37d2bf9b" />
        </bsdf>
        <texture type="bitmap" name="normalmap">
            <string name="filename" value="normal_map_plane_sphere.texture0.png" />
            <string name="filter_type" value="bilinear" />
            <string name="wrap_mode" value="repeat" />
            <transform name="to_uv">
                <scale x="4.0" y="2.0" />
            </transform>
            <boolean name="raw" value="true" />
        </texture>
        <boolean name="use_shadowing_function" value="false" />
        <boolean name="flip_invalid_normals" value="false" />
    </bsdf>
    <emitter type="point" id="light_0">
        <point name="position" x="-4.0" y="4.0" z="3.0" />
        <rgb name="intensity" value="1.0, 1.0, 1.0" />
    </emitter>
    <shape type="rectangle" id="object_0">
        <transform name="to_world">
            <scale x="3.0" y="3.0" z="3.0" />
            <rotate x="1.0" y="0.0" z="0.0" angle="-90.0" />
        </transform>
        <ref id="mat_rough_floor" name="bsdf" />
    </shape>
    <shape type="sphere" id="object_1">
        <point name="center" x="0.0" y="1.0" z="0.0" />
        <float name="radius" value="1.0" />
        <ref id="mat_rough_ball" name="bsdf" />
    </shape>
</scene>
