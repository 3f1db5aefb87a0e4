<?xml version="1.0" encoding="utf-8"?>
<scene version="3.0.0">
    <!-- phongref setup 'mesh_sphere_16x12': Phong shading (Foley §16.2.5): a uv sphere of 16×12 quads, its vertex normals interpolated and the model evaluated at every point; its silhouette stays polygonal. -->
    <integrator type="classic">
        <rgb name="Ia" value="0.3, 0.3, 0.3" />
        <rgb name="background" value="0.0, 0.0, 0.0" />
        <boolean name="shadows" value="false" />
        <point name="eye" x="0.0" y="0.5" z="5.0" />
        <vector name="fatt_light_0" x="1.0" y="0.0" z="0.0" />
        <boolean name="fatt_clamp_light_0" value="false" />
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="40.0" />
        <string name="fov_axis" value="x" />
        <float name="near_clip" value="1e-05" />
        <float name="far_clip" value="100000000.0" />
        <transform name="to_world">
            <lookat origin="0.0, 0.5, 5.0" target="0.0, 0.0, 0.0" up="0.0, 1.0, 0.0" />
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
    <bsdf type="classic_phong" id="mat_plastic">
        <rgb name="ki" value="0.0, 0.0, 0.0" />
        <float name="ka" value="0.2" />
        <float name="kd" value="0.6" />
        <float name="ks" value="0.4" />
        <float name="n" value="20.0" />
        <rgb name="Od" value="0.8, 0.2, 0.1" />
        <rgb name="Os" value="1.0, 1.0, 1.0" />
        <string name="lobe" value="phong" />
    </bsdf>
    <emitter type="point" id="light_0">
        <point name="position" x="-3.0" y="3.0" z="5.0" />
        <rgb name="intensity" value="1.0, 1.0, 1.0" />
    </emitter>
    <shape type="ply" id="object_0">
        <string name="filename" value="mesh_sphere_16x12.object_0.ply" />
        <boolean name="face_normals" value="false" />
        <ref id="mat_plastic" name="bsdf" />
    </shape>
</scene>
