<?xml version="1.0" encoding="utf-8"?>
<scene version="3.0.0">
    <!-- phongref setup 'problem_vertex_normals': Unrepresentative vertex normals (Foley §16.2.6, Fig. 16.21): a corrugated sheet whose averaged vertex normals all point straight up; Gouraud-shaded it looks flat. -->
    <integrator type="classic">
        <rgb name="Ia" value="0.1, 0.1, 0.1" />
        <rgb name="background" value="0.0, 0.0, 0.0" />
        <boolean name="shadows" value="false" />
        <point name="eye" x="0.0" y="-3.2" z="3.2" />
        <string name="gouraud_meshes" value="object_0" />
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="45.0" />
        <string name="fov_axis" value="x" />
        <float name="near_clip" value="1e-05" />
        <float name="far_clip" value="100000000.0" />
        <transform name="to_world">
            <lookat origin="0.0, -3.2, 3.2" target="0.0, 0.0, 0.0" up="0.0, 0.0, 1.0" />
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
    <bsdf type="classic_phong" id="mat_tin">
        <rgb name="ki" value="0.0, 0.0, 0.0" />
        <float name="ka" value="0.3" />
        <float name="kd" value="0.8" />
        <float name="ks" value="0.0" />
        <float name="n" value="1.0" />
        <rgb name="Od" value="0.7, 0.75, 0.8" />
        <rgb name="Os" value="1.0, 1.0, 1.0" />
        <string name="lobe" value="phong" />
    </bsdf>
    <emitter type="directional" id="light_0">
        <vector name="direction" x="1.0" y="0.3" z="-0.6" />
        <rgb name="irradiance" value="1.0, 1.0, 1.0" />
    </emitter>
    <shape type="ply" id="object_0">
        <string name="filename" value="problem_vertex_normals.object_0.ply" />
        <boolean name="face_normals" value="false" />
        <ref id="mat_tin" name="bsdf" />
        <emitter type="area">
            <texture type="mesh_attribute" name="radiance">
                <string name="name" value="vertex_color" />
            </texture>
        </emitter>
    </shape>
</scene>
