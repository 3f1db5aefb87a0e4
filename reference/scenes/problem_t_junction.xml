<?xml version="1.0" encoding="utf-8"?>
<scene version="3.0.0">
    <!-- phongref setup 'problem_t_junction': Shared vertices (Foley §16.2.6): two small quads beside a large one whose edge passes through their shared vertex without holding it (a T-junction); a light just above that vertex makes the Gouraud shading jump along the edge. -->
    <integrator type="classic">
        <rgb name="Ia" value="0.0, 0.0, 0.0" />
        <rgb name="background" value="0.0, 0.0, 0.0" />
        <boolean name="shadows" value="false" />
        <point name="eye" x="1.0123" y="0.9871" z="3.0" />
        <vector name="fatt_light_0" x="0.0" y="0.0" z="1.0" />
        <boolean name="fatt_clamp_light_0" value="false" />
        <string name="gouraud_meshes" value="object_0" />
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="45.0" />
        <string name="fov_axis" value="x" />
        <float name="near_clip" value="1e-05" />
        <float name="far_clip" value="100000000.0" />
        <transform name="to_world">
            <lookat origin="1.0123, 0.9871, 3.0" target="1.0123, 0.9871, 0.0" up="0.0, 1.0, 0.0" />
        </transform>
        <film type="hdrfilm">
            <integer name="width" value="128" />
            <integer name="height" value="128" />
            <string name="pixel_format" value="rgb" />
            <string name="component_format" value="float32" />
            <rfilter type="box" />
        </film>
        <sampler type="stratified">
            <integer name="sample_count" value="4" />
            <boolean name="jitter" value="false" />
        </sampler>
    </sensor>
    <bsdf type="classic_phong" id="mat_white">
        <rgb name="ki" value="0.0, 0.0, 0.0" />
        <float name="ka" value="0.0" />
        <float name="kd" value="1.0" />
        <float name="ks" value="0.0" />
        <float name="n" value="1.0" />
        <rgb name="Od" value="1.0, 1.0, 1.0" />
        <rgb name="Os" value="1.0, 1.0, 1.0" />
        <string name="lobe" value="phong" />
    </bsdf>
    <emitter type="point" id="light_0">
        <point name="position" x="1.0" y="1.0" z="0.4" />
        <rgb name="intensity" value="0.5, 0.5, 0.5" />
    </emitter>
    <shape type="ply" id="object_0">
        <string name="filename" value="problem_t_junction.object_0.ply" />
        <boolean name="face_normals" value="false" />
        <ref id="mat_white" name="bsdf" />
        <emitter type="area">
            <texture type="mesh_attribute" name="radiance">
                <string name="name" value="vertex_color" />
            </texture>
        </emitter>
    </shape>
</scene>
